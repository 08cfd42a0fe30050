"""The tables of FMU variables in docs/fmus.md, generated from the models' signal table.

``python -m orchestrator.supply.variable_tables`` prints them; a test keeps the copy in
docs/fmus.md identical.
"""

from __future__ import annotations

from .build import BUILTIN_FMUS, model_identifier
from .model_xml import signal_table

AXES = ("x", "y", "z", "rx", "ry", "rz")


def _start(row) -> str:
    if row.causality == "output":
        return ""
    return str(row.start).lower() if isinstance(row.start, bool) else repr(row.start)


def _causality(row) -> str:
    return f"{row.causality} (tunable)" if getattr(row, "tunable", False) else row.causality


def _rows(table: dict) -> list[str]:
    """One line a variable; the six axis variables ``name_x .. name_rz`` share one line."""
    lines: list[str] = []
    done: set[str] = set()
    for name, row in table.items():
        if name in done:
            continue
        base = name[:-2] if name.endswith("_x") else None
        found = [table.get(f"{base}_{a}") for a in AXES] if base else []
        group = [r for r in found if r is not None]
        unit = row.unit if row.type == "Real" else ""
        if group and len(group) == len(AXES):
            done.update(f"{base}_{a}" for a in AXES)
            starts = [_start(r) for r in group]
            start = starts[0] if len(set(starts)) == 1 else ", ".join(
                f"{a}: {v}" for a, v in zip(AXES, starts))
            units = dict.fromkeys(r.unit for r in group if r.type == "Real")
            unit = " / ".join(units) + (" (rx, ry, rz)" if len(units) > 1 else "")
            description = row.description.removesuffix(", axis x")
            lines.append(f"| `{base}_*` | {_causality(row)} | {row.type} | {unit} | {start} | "
                         f"{description}; `*` = x, y, z, rx, ry, rz |")
        else:
            lines.append(f"| `{name}` | {_causality(row)} | {row.type} | {unit} | {_start(row)} "
                         f"| {row.description} |")
    return lines


def fmu_tables_markdown() -> str:
    lines = []
    for key, (_, model_class) in BUILTIN_FMUS.items():
        lines += [f"**`{key}`** — `{model_identifier(key)}.fmu`: {model_class.DESCRIPTION}", "",
                  "| variable | causality | type | unit | start | description |",
                  "|---|---|---|---|---|---|", *_rows(signal_table(model_class)), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(fmu_tables_markdown())
