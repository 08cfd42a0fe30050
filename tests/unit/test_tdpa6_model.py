"""The 6-DOF passivity observer/controller (hapticfmu.models.passivity_control6), driven
directly: per axis it is six 1-DOF controllers to the bit; off it passes the force; on the
6-D port it is the law of its docstring, written out afresh here."""

from __future__ import annotations

import math
import random

import pytest

from hapticfmu.models import PassivityControl, PassivityControl6
from hapticfmu.models.axis_names import AXES, HOME_MASS

T = 1e-3
# Per-axis settings that exercise every branch of the 1-DOF model.
AXIS_SETTINGS = {"x": {"velocity_from_position": True}, "y": {"mode": 2, "b_device": 0.02},
                 "z": {"alpha_max": 5.0}, "rx": {"v_min": 0.05, "velocity_from_position": True},
                 "ry": {"E_max": 1e-3, "mode": 2, "b_device": 0.0164519}, "rz": {"mode": 0}}


def six_axis_params(port: int = 0, **extra):
    changes = {f"{k}_{a}": v for a, s in AXIS_SETTINGS.items() for k, v in s.items()}
    return PassivityControl6.Params(port=port, **{**changes, **extra})


def drive(n: int, seed: int):
    """n samples of (x, v, F_env) per axis: a random walk, its noisy rate, a spring's force
    with noise (so the port is now passive, now active)."""
    rng = random.Random(seed)
    x = [0.0] * 6
    for _ in range(n):
        rows = []
        for i in range(6):
            v = rng.gauss(0.0, 0.1)
            x[i] += v * T
            rows.append((x[i], v + rng.gauss(0.0, 0.01), -500.0 * x[i] + rng.gauss(0.0, 0.2)))
        yield rows


def six_axis_inputs(rows):
    return [rows[i][s] for s in range(3) for i in range(6)]  # signal-major, as INPUTS


def test_per_axis_it_is_six_independent_one_dof_controllers_to_the_bit():
    params = six_axis_params()
    six = PassivityControl6(params)
    six.reset(0.0)
    ones = [PassivityControl(PassivityControl.Params(
        **{"b_device": getattr(params, f"b_device_{a}"), **s})) for a, s in AXIS_SETTINGS.items()]
    for one in ones:
        one.reset(0.0)
    acted = set()
    for k, rows in enumerate(drive(600, seed=1)):
        y = six.outputs(k * T, six_axis_inputs(rows))
        six.advance(k * T, T, six_axis_inputs(rows))
        expected = []
        for one, u in zip(ones, rows):
            expected.append(one.outputs(k * T, u))
            one.advance(k * T, T, u)
        assert y[:18] == tuple(expected[i][s] for s in range(3) for i in range(6))
        assert y[18] == sum(e for _, e, _ in expected)
        acted |= {a for a, (_, _, alpha) in zip(AXES, expected) if alpha > 0.0}
    assert acted == {"x", "y", "z", "rx", "ry"}  # every controlled axis acted, rz (off) not


@pytest.mark.parametrize("port", [0, 1])
def test_with_the_controller_off_it_is_the_identity_on_the_force(port):
    model = PassivityControl6(PassivityControl6.Params(port=port,
                                                       **{f"mode_{a}": 0 for a in AXES}))
    model.reset(0.0)
    for k, rows in enumerate(drive(300, seed=2)):
        u = six_axis_inputs(rows)
        y = model.outputs(k * T, u)
        model.advance(k * T, T, u)
        assert y[:6] == tuple(r[2] for r in rows) and y[12:18] == (0.0,) * 6


def port_reference(n: int, seed: int):
    """The 6-D port's observer and controller from the docstring, afresh: per axis the held
    force's work; one budget; the deficit paid by alpha_i = a M_n_i. Yields (F, E_i, E)."""
    stored, x_last, f_last = [0.0] * 6, [0.0] * 6, [0.0] * 6
    masses = [HOME_MASS[a] for a in AXES]
    for k, rows in enumerate(drive(n, seed)):
        h = T if k else 0.0
        for i, (x, _, _) in enumerate(rows):
            stored[i] -= f_last[i] * (x - x_last[i]) if k else 0.0
        v = [r[1] for r in rows]
        deficit = -(sum(stored) - h * sum(r[2] * vi for r, vi in zip(rows, v)))
        weight = sum(m * vi * vi for m, vi in zip(masses, v))
        a = deficit / (h * weight) if deficit > 0.0 and k else 0.0
        force = [r[2] - a * m * vi for r, m, vi in zip(rows, masses, v)]
        energies = [s - f * vi * h for s, f, vi in zip(stored, force, v)]
        yield force, energies, sum(energies)
        x_last, f_last = [r[0] for r in rows], force


def test_on_the_6d_port_one_budget_is_kept_and_energy_moves_between_axes():
    model = PassivityControl6(PassivityControl6.Params(port=1))
    model.reset(0.0)
    negative_axis = False
    for k, (rows, (force, energies, total)) in enumerate(zip(drive(800, seed=3),
                                                              port_reference(800, seed=3))):
        u = six_axis_inputs(rows)
        y = model.outputs(k * T, u)
        model.advance(k * T, T, u)
        for ours, theirs in zip(y[:6] + y[6:12], force + energies):
            assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-15)
        assert y[18] == pytest.approx(total, rel=1e-9, abs=1e-15)
        assert y[18] >= -1e-15  # the budget: the 6-D port never active
        negative_axis |= min(y[6:12]) < -1e-6
        # the damping's shape: alpha_i / M_n_i is one rate a on every axis
        rates = {round(alpha / HOME_MASS[a], 6) for a, alpha in zip(AXES, y[12:18])}
        assert len(rates) == 1 and math.isfinite(rates.pop())
    assert negative_axis  # an axis below 0 on energy another axis holds: no damping for it
