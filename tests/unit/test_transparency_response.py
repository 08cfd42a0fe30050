"""The time-domain readings filter the force through the discrete Yv by its coefficients
(hapticfmu.analysis.transparency._response): the same response as python-control's
forced_response, kept here as the reference, for a proper and a strictly proper model."""

from __future__ import annotations

import control
import numpy as np
import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.transparency import _response, discrete_virtual_admittance


@pytest.mark.parametrize(("p", "reading"), [(LoopParams(), "wall"), (LoopParams(Bc=3.0), "wall"),
                                            (LoopParams(Bc=2.0, Kc=100.0), "paper")])
def test_the_filtered_response_is_control_forced_response(p, reading):
    force = np.random.default_rng(7).normal(size=2000)
    t = np.arange(len(force)) * p.T
    for model in (discrete_virtual_admittance(p, reading),  # Yv: proper
                  control.sample_system(control.tf([1.0], [p.B, p.K]), p.T, method="zoh")):
        expected = np.asarray(control.forced_response(model, T=t, U=force).outputs)
        got = _response(model, force)
        assert np.max(np.abs(got - expected)) <= 1e-14 * np.max(np.abs(expected))
