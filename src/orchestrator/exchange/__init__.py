"""Exchange: the loop for other tools, as a standard SSP archive and as one FMU (the FMU
container), and FMU copies that start from a scenario's values. Built on the core; it never
runs a step itself."""
