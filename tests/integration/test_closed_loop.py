"""The closed loop through the real FMUs against the exact sampled-data recursion and the paper."""

from __future__ import annotations

import control
import numpy as np
import pytest

M, B_DEV, K, B_WALL, T = 0.6576, 1.566, 200.0, 1.0, 1e-3


def exact_typical_loop(n_points: int, F_h: float = 2.0, wall_delay: int = 0, period: float = T):
    """x_k, v_k, F_wall_k of the paper's typical loop, discretized exactly (ZOH) by
    python-control; the wall force computed from the sample ``wall_delay`` steps back."""
    plant = control.ss([[0, 1], [0, -B_DEV / M]], [[0], [1 / M]], np.eye(2), [[0], [0]])
    d = plant.sample(period, method="zoh")
    Ad, Bd = np.asarray(d.A), np.asarray(d.B)[:, 0]
    z = np.zeros((n_points, 2))
    wall = np.zeros(n_points)
    for k in range(n_points):
        wall[k] = -K * z[k, 0] - B_WALL * z[k, 1]
        if k + 1 < n_points:
            applied = wall[k - wall_delay] if k >= wall_delay else 0.0
            z[k + 1] = Ad @ z[k] + Bd * (F_h + applied)
    return z[:, 0], z[:, 1], wall


def test_gauss_seidel_loop_equals_exact_sampled_data_recursion(simulate_scenario):
    y, t, result = simulate_scenario("paper-typical", "plant.load=0", stop_time=2.0)
    assert result.steps == 2000 and len(t) == 2001
    x, v, wall = exact_typical_loop(len(t))
    np.testing.assert_allclose(y["plant.x"], x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y["plant.v"], v, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y["wall.F"], wall, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y["zoh.F"], wall, rtol=0, atol=1e-9)  # no delay through the chain


def test_jacobi_adds_one_step_per_feedthrough_component(simulate_scenario):
    """Jacobi: wall, controller, dob and zoh each add one step, so the wall force applied over
    [t_k, t_k+1) is computed from x_{k-4}; the operator's force is not delayed."""
    y, t, _ = simulate_scenario("paper-typical", "plant.load=0", stop_time=2.0, master="jacobi")
    x4, v4, _ = exact_typical_loop(len(t), wall_delay=4)
    np.testing.assert_allclose(y["plant.x"], x4, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y["plant.v"], v4, rtol=0, atol=1e-9)
    for other in (3, 5):
        x_other, _, _ = exact_typical_loop(len(t), wall_delay=other)
        assert np.max(np.abs(y["plant.x"] - x_other)) > 1e-5
    # The zoh output lags the wall force by exactly three samples (controller, dob, zoh).
    np.testing.assert_allclose(y["zoh.F"][3:], y["wall.F"][:-3], rtol=0, atol=1e-12)


def _overshoot(x):
    final = x[-1]
    return (x.max() - final) / final


def test_paper_steady_states_and_overshoot(simulate_scenario):
    typical, _, _ = simulate_scenario("paper-typical")
    dob, _, _ = simulate_scenario("paper-dob")
    proposed, _, _ = simulate_scenario("paper-proposed")
    # Fig. 10: the wall pushes back with |F_h + load| = 1.5 N, not 2 N.
    assert typical["wall.F"][-1] == pytest.approx(-1.5, abs=1e-3)
    assert typical["plant.x"][-1] == pytest.approx(1.5 / K, rel=1e-3)
    # Fig. 11 and 13: the DOB cancels the load, the full 2.0 N is displayed.
    for y in (dob, proposed):
        assert y["wall.F"][-1] == pytest.approx(-2.0, abs=1e-3)  # 5 s: ringing is down to 1e-4
        assert y["dob.d_hat"][-1] == pytest.approx(-0.5, abs=1e-6)
    # the disabled DOB of the typical scheme still observes the load
    assert typical["dob.d_hat"][-1] == pytest.approx(-0.5, abs=1e-6)
    assert _overshoot(proposed["plant.x"]) < _overshoot(dob["plant.x"])
    assert _overshoot(dob["plant.x"]) > 0.5  # the resonance of Fig. 10/11 (zeta ~ 0.11)


def test_gauss_seidel_result_is_independent_of_component_declaration_order(simulate_scenario,
                                                                           tmp_path):
    from orchestrator.core.scenario import BUILTIN_DIR

    text = (BUILTIN_DIR / "paper-typical.toml").read_text()
    head, tables = text.split("[components.operator]")
    body, connections = ("[components.operator]" + tables).split("# output -> the inputs")
    blocks = body.strip().split("\n\n")
    reordered = head + "\n\n".join(reversed(blocks)) + "\n\n# output -> the inputs" + connections
    path = tmp_path / "reordered.toml"
    path.write_text(reordered)
    a, _, _ = simulate_scenario("paper-typical", stop_time=0.5)
    b, _, _ = simulate_scenario(str(path), stop_time=0.5)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_multi_rate_controller_at_2ms_equals_the_exact_2ms_sampled_loop(simulate_scenario,
                                                                        tmp_path):
    """The plant steps at 1 ms, everything else at 2 ms: between its samples the controller
    holds its force, so the plant sees the exact 2 ms sampled-data loop."""
    path = tmp_path / "multirate.toml"
    path.write_text('extends = "paper-typical"\n' + "".join(
        f"[components.{c}]\nstep = 0.002\n" for c in ("operator", "wall", "controller",
                                                         "dob", "zoh")))
    y, t, result = simulate_scenario(str(path), "plant.load=0", stop_time=1.0)
    assert len(t) == 1001
    x, v, wall = exact_typical_loop(501, period=2e-3)
    np.testing.assert_allclose(y["plant.x"][::2], x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y["wall.F"][::2], wall, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(y["wall.F"][1::2], y["wall.F"][:-1:2])  # held in between
