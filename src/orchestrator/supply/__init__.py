"""FMU supply: the component FMUs built (FMI 2.0 and 3.0) into the content-addressed cache,
their model descriptions written and kept parsed, archives checked, variable tables for the
docs. Nothing here runs an FMU; the FMU tests guard it."""
