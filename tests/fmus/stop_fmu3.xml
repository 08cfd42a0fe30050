<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="HapticStop" instantiationToken="{6d5b4c1e-0000-4000-8000-0000000057a3}" description="Test-only: fmi3DoStep asks to terminate the simulation at stop_time">
  <CoSimulation modelIdentifier="HapticStop" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="stop_time" valueReference="1" causality="parameter" variability="fixed" start="1e300"/>
    <Float64 name="u" valueReference="2" causality="input" start="0"/>
    <Float64 name="y" valueReference="3" causality="output"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2" dependenciesKind="dependent"/>
    <InitialUnknown valueReference="3" dependencies="2" dependenciesKind="dependent"/>
  </ModelStructure>
</fmiModelDescription>
