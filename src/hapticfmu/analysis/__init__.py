"""The paper's analysis with python-control: transmitted admittance, the index J, Bc tuning.

Never imports the orchestrator: it works on parameters (a scenario's, or those a recording
carries in its ``hapticfmu.parameters`` metadata).
"""

from typing import Any

__all__ = [
    "LoopParams",
    "continuous_admittance",
    "index_frequency_domain",
    "index_parseval",
    "sampled_data_admittance",
    "sampled_data_loop",
    "settling_time",
    "virtual_admittance",
]

# Imported on first use: python-control takes a second to import, and the run's verdict
# needs only the numpy modules of this package (loop, matrices).
_LAZY = {"LoopParams": "loop", "continuous_admittance": "admittance",
         "sampled_data_admittance": "admittance", "sampled_data_loop": "admittance",
         "virtual_admittance": "admittance", "settling_time": "stability",
         "index_frequency_domain": "transparency", "index_parseval": "transparency"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
