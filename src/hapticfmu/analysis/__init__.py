"""The paper's analysis with python-control: transmitted admittance, the index J, Bc tuning.

Never imports the orchestrator: it works on parameters (a scenario's, or those a recording
carries in its ``hapticfmu.parameters`` metadata).
"""

from .admittance import (
    continuous_admittance,
    sampled_data_admittance,
    sampled_data_loop,
    virtual_admittance,
)
from .loop import LoopParams
from .stability import settling_time
from .transparency import index_frequency_domain, index_parseval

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
