"""Time-domain passivity on the 6-DOF device through the FMUs (scenario paper6-tdpa): walls
past the Z-width on x (20000 N/m, 3.9x its 5126 N/m) and ry (500 N.m/rad, 1.26x its
397 N.m/rad) held by the per-axis observer/controller where the plain loop diverges. One short
run of each, shared."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.stability import pole_boundary
from hapticfmu.models.axis_names import AXES, HOME_DAMPING, HOME_MASS
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare

STOP = 1.0  # [s]
OFF = [f"tdpa.mode_{a}=0" for a in AXES]


def zwidth(axis: str, B: float) -> float:
    return pole_boundary(LoopParams(m=HOME_MASS[axis], b=HOME_DAMPING[axis], B=B, wall_bd=True))


def run(changes):
    return simulate_to_arrays(prepare("paper6-tdpa", changes, stop_time=STOP))


def growth(y, axis: str) -> float:
    """The pose's peak-to-peak over the run's last 0.1 s over that of its first 0.1 s."""
    q = y[f"plant.x_{axis}"]
    return float(np.ptp(q[-100:]) / np.ptp(q[:100]))


@pytest.fixture(scope="module")
def held():
    return run([])


def test_the_walls_are_past_each_axis_zwidth_and_the_plain_loop_diverges_on_each():
    values = prepare("paper6-tdpa").parameter_values()
    assert float(values["wall.K_x"]) > 3.5 * zwidth("x", float(values["wall.B_x"]))
    assert float(values["wall.K_ry"]) > 1.2 * zwidth("ry", float(values["wall.B_ry"]))
    plain, _ = run(OFF)  # both walls: each axis's oscillation grows ~2x every 0.1 s
    assert growth(plain, "x") > 50.0 and growth(plain, "ry") > 50.0
    ry_alone, _ = run([*OFF, "wall.K_x=200"])
    assert growth(ry_alone, "ry") > 50.0


def test_the_per_axis_controller_holds_them_passive_on_every_axis(held):
    y, t = held
    assert t[-1] == pytest.approx(STOP)
    assert np.max(np.abs(y["plant.x_x"])) < 1e-3 and np.max(np.abs(y["plant.x_ry"])) < 1e-3
    assert growth(y, "x") < 1.0 and growth(y, "ry") < 1.0  # decaying
    for a in AXES:
        assert np.min(y[f"tdpa.E_{a}"]) >= -1e-9
        # the true work of the controller's force on the plant's own pose, exact for a held
        # force (generalized forces are conjugate to q): bounded, near 0 from below
        q = y[f"plant.x_{a}"]
        work = -np.cumsum(y[f"tdpa.F_{a}"][:-1] * np.diff(q))
        assert np.min(work) > -1e-6
        assert np.max(np.abs(-np.cumsum(y[f"zoh.F_{a}"][:-1] * np.diff(q)))) < 2e-3
    assert np.array_equal(y["tdpa.E_port"], sum(y[f"tdpa.E_{a}"] for a in AXES))
    assert np.mean(y["tdpa.F_x"][t >= STOP - 0.2]) == pytest.approx(-2.0, rel=0.05)  # the push


def test_on_the_6d_port_one_budget_holds_them_while_axes_exchange_energy():
    y, _ = run(["tdpa.port=1"])
    assert growth(y, "x") < 1.0 and growth(y, "ry") < 1.0
    assert np.min(y["tdpa.E_port"]) >= -1e-9
    assert np.min(y["tdpa.E_x"]) < -1e-4  # x active on what the z guide took in
    assert np.max(y["tdpa.E_z"]) > 1e-4


def test_hapticfmu_tdpa_reads_the_6dof_loop_per_axis(monkeypatch):
    from typer.testing import CliRunner

    from orchestrator.cli.app import app, out

    result = CliRunner().invoke(app, ["tdpa", "paper6-tdpa", "--K", "20000", "--stop-time",
                                      "0.5", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)["rows"]
    assert [(r["mode"], r["port"], r["held"]) for r in rows] == [(0, 0, False), (1, 0, True),
                                                                 (2, 0, True)]
    for r in rows[1:]:
        assert [a["axis"] for a in r["axes"]] == list(AXES)
        assert min(a["observed_energy_min_J"] for a in r["axes"]) >= -1e-9
        assert r["observed_port_energy_min_J"] >= -1e-9
    # The console's width is read once, when the CLI is imported: COLUMNS set now is too late.
    monkeypatch.setattr(out, "width", 250)
    table = CliRunner().invoke(app, ["tdpa", "paper6-tdpa", "--K", "20000", "--stop-time",
                                     "0.3"])
    assert table.exit_code == 0, table.output
    rows = [line for line in table.stdout.splitlines() if line.startswith("│ 20000")]
    assert ["no: grows" in rows[0], "yes" in rows[1], "yes" in rows[2]] == [True] * 3
    assert "(per axis)" in table.stdout and "J_x [m^2/s]" in table.stdout
