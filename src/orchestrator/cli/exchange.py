"""Commands that hand the loop to other tools: an SSP archive, one FMU."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .app import FMI_HELP, Assignments, Fmi, app, fmi_version, out, reported
from .paths import writable_file


@app.command("export-ssp")
def export_ssp(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-proposed).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="The .ssp archive to write.")] =
        Path("system.ssp"),
    assignments: Assignments = None,
    fmi: Annotated[Optional[Fmi], typer.Option("--fmi", help=FMI_HELP)] = None,
) -> None:
    """Write a scenario as a standard SSP 1.0 archive (SystemStructure.ssd + the FMUs)."""
    from ..exchange.ssp import export_ssp as write
    from ..runner import prepare

    with reported():
        writable_file(output, "-o", (".ssp",))
        system = prepare(scenario, assignments or [], fmi=fmi_version(fmi))
        out.print(f"ssp: {write(system, output)}")


@app.command("export-fmu")
def export_fmu(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-proposed).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="The .fmu to write.")] =
        Path("loop.fmu"),
    assignments: Assignments = None,
    with_operator: Annotated[bool, typer.Option(
        "--with-operator", help="Put the scenario's operator inside too (default: its force is "
        "the FMU's input, for the importing tool's own human model).")] = False,
    fmi: Annotated[Optional[Fmi], typer.Option("--fmi", help=FMI_HELP + " The container is "
                                               "an FMU of that version too.")] = None,
) -> None:
    """Write the whole closed loop as one co-simulation FMU (an FMU container, Jacobi)."""
    from ..exchange.container import export_fmu as write
    from ..runner import prepare

    with reported():
        writable_file(output, "-o", (".fmu",))
        system = prepare(scenario, assignments or [], fmi=fmi_version(fmi))
        if system.experiment.master != "jacobi":
            out.print(f"note: the container steps Jacobi; '{system.scenario.name}' says "
                      f"{system.experiment.master} (compare with --master jacobi)")
        out.print(f"fmu: {write(system, output, with_operator=with_operator)}")
