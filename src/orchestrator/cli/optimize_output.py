"""What ``hapticfmu optimize`` prints: its weight option checked, the curves and minima as a
table or JSON."""

from __future__ import annotations

import math
from typing import Optional

from ..errors import ScenarioError
from .app import Table, out, print_json


def weight_option(spec: Optional[str], hz: Optional[float], T: float):
    """--weight or --weight-hz as a Weight, checked against the sample period T [s]."""
    from hapticfmu.analysis.weight import Weight

    if spec is not None and hz is not None:
        raise ScenarioError(f"--weight {spec} and --weight-hz {hz:g}: give one of them")
    if hz is not None and not 0.0 < hz < math.inf:
        raise ScenarioError(f"--weight-hz {hz:g}: expected a positive frequency [Hz]")
    try:
        w1 = Weight.parse(spec) if spec is not None else Weight("lowpass", 0.0, hz or 60.0)
    except ValueError as exc:  # "weight SPEC: ..."
        raise ScenarioError(f"--{exc}") from None
    if w1.kind == "band" and w1.high_hz > 0.5 / T:
        raise ScenarioError(f"--weight {spec}: the band ends above the Nyquist frequency "
                            f"{0.5 / T:g} Hz")
    return w1


def depth_text(d, param: str) -> str:
    ends = ("from the range's low end" if d.open_ends[0] else "") + (
        " to its high end" if d.open_ends[1] else "")
    return (f"J_min/J(low) = {d.ratio:.4g}; within 10 % of J_min for {param} in "
            f"{d.basin[0]:.4g}..{d.basin[1]:.4g}" + (f" ({ends.strip()})" if ends else ""))


def print_curves(curves, name, param, reading, w1, db_grid, cosim, as_json) -> None:
    """The curves and minima; ``db_grid`` is (the dB band [rad/s], its spacing)."""
    from ..studies.optimize import DB_POINTS

    db_band, spacing = db_grid
    columns = ["value", "J Eq.12 continuous", "J Eq.12 sampled", "dB mismatch", "ISE sampled",
               "ISE continuous",
               *(["J Eq.11 co-sim", "J Eq.12 on that input", "ISE co-sim"] if cosim else [])]
    if as_json:
        print_json({"scenario": name, "parameter": param, "reading": reading,
                    "weight": w1.spec,
                    "weight_hz": w1.high_hz if w1.kind == "lowpass" else None,
                    "db_band_rad_per_s": list(db_band), "db_points": DB_POINTS,
                    "db_grid": spacing,
                    "rows": [{c: row.get(c, float("nan")) for c in columns}
                             for row in curves.rows],
                    "minima": [{"curve": label, "value": x, "J": j,
                                "note": curves.notes.get(label, ""),
                                "J_over_J_at_low": curves.depths[label].ratio,
                                "basin_within_10pc": list(curves.depths[label].basin),
                                "basin_reaches_ends": list(curves.depths[label].open_ends)}
                               for label, (x, j) in curves.minima.items()]})
        return
    table = Table(param, *columns[1:], title=f"J({param}), Yv reading '{reading}', "
                  f"w1 {w1.spec}; dB mismatch in dB^2 over {db_band[0]:g}-{db_band[1]:g} "
                  f"rad/s, {DB_POINTS} {spacing}-spaced points; position ISE of the step in m^2 s")
    for row in curves.rows:
        table.add_row(*(f"{row.get(c, float('nan')):.6g}" for c in columns))
    out.print(table)
    for label, (x, j) in curves.minima.items():
        note = f" ({curves.notes[label]})" if curves.notes.get(label) else ""
        out.print(f"minimum of {label}: {param} = {x:.6g}, J = {j:.6g}{note}; "
                  f"{depth_text(curves.depths[label], param)}", markup=False)
