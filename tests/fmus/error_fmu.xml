<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HapticError" guid="{6d5b4c1e-0000-4000-8000-00000000e220}" variableNamingConvention="structured" description="Test-only: returns fmi2Error from fmi2DoStep at fail_time">
  <CoSimulation modelIdentifier="HapticError" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="fail_time" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3" dependencies="2" dependenciesKind="dependent"/></Outputs>
    <InitialUnknowns><Unknown index="3" dependencies="2" dependenciesKind="dependent"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
