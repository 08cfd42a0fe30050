"""/timing: each step's compute time and slack beside its lateness, and their statistics."""

from __future__ import annotations

import pytest

from orchestrator.run_io.pacing import Pacer

from helpers.cli import in_process
from helpers.clocks import VirtualClock


def test_each_point_says_how_long_its_step_took_and_what_was_left_of_the_period():
    clock = VirtualClock(tick_ns=0)  # time moves only when told
    pacer = Pacer(1.0, clock=clock)
    pacer.spin_ns = 0
    pacer.begin(1_000_000)  # 1 ms
    seen = []
    for k, work_us in enumerate((200, 300, 1500, 100, 0)):
        assert pacer.wait(k)
        seen.append(tuple(pacer.values))
        clock.work(work_us * 1000)
    lateness, _, compute, slack = zip(*seen)
    assert compute == pytest.approx((0.0, 200e-6, 300e-6, 1500e-6, 100e-6), abs=1e-12)
    assert slack == pytest.approx((1e-3, 800e-6, 700e-6, -500e-6, 900e-6), abs=1e-12)
    assert lateness == pytest.approx((0.0, 0.0, 0.0, 500e-6, 0.0), abs=1e-12)  # it overran
    stats = pacer.stats()
    assert (stats.compute_max, stats.slack_min) == pytest.approx((1500e-6, -500e-6), abs=1e-12)
    assert stats.compute_p50 == pytest.approx(200e-6, abs=1e-6)  # of 4 steps: 100 200 300 1500
    assert stats.metadata()["slack_min_s"] == repr(stats.slack_min)
    assert "compute p50 200 us, p99 1500 us, max 1500 us, slack min -500 us" in stats.line()


def test_a_paced_recording_holds_compute_and_slack(fmus, tmp_path):
    from hapticfmu.results import read

    out = tmp_path / "paced.mcap"
    assert in_process("run", "--realtime", "4", "--stop-time", "0.2", "-o", str(out),
                      cwd=tmp_path).returncode == 0
    rec = read(out)
    compute, slack = rec["timing.compute"], rec["timing.slack"]
    assert compute[0] == 0.0 and (compute[1:] > 0).all()
    assert slack == pytest.approx(0.25e-3 - compute, abs=1e-12)  # 1 ms at 4x: 0.25 ms
    assert rec.units["timing.compute"] == rec.units["timing.slack"] == "s"
    timing = rec.metadata["hapticfmu.timing"]
    assert float(timing["compute_max_s"]) == pytest.approx(compute.max(), abs=1e-9)
