"""The README's tables of FMU variables, generated from the models' signal table.

``python -m orchestrator.docs`` prints them; a test keeps the README's copy identical.
"""

from __future__ import annotations

from .build import BUILTIN_FMUS, model_identifier
from .model_description import signal_table


def fmu_tables_markdown() -> str:
    lines = []
    for key, (_, model_class) in BUILTIN_FMUS.items():
        lines += [f"**`{key}`** — `{model_identifier(key)}.fmu`: {model_class.DESCRIPTION}", "",
                  "| variable | causality | type | unit | start | description |",
                  "|---|---|---|---|---|---|"]
        for name, row in signal_table(model_class).items():
            if row.causality == "output":
                start = ""
            elif isinstance(row.start, bool):
                start = str(row.start).lower()
            else:
                start = repr(row.start)
            unit = row.unit if row.type == "Real" else ""
            lines.append(f"| `{name}` | {row.causality} | {row.type} | {unit} | {start} | "
                         f"{row.description} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(fmu_tables_markdown())
