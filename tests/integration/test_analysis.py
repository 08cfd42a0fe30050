"""The analysis and the co-simulation check each other."""

from __future__ import annotations

import numpy as np
import pytest

from hapticfmu.analysis import (
    LoopParams,
    continuous_admittance,
    index_frequency_domain,
    index_parseval,
    sampled_data_admittance,
)
from hapticfmu.analysis.transparency import index_time_domain
from orchestrator.studies.measure import exponential_response, loop_params, measure_admittance


@pytest.fixture
def command(fmus, tmp_path):
    """``hapticfmu`` in this process (tests/helpers/cli.py): what the sweep and optimize
    commands print, write and exit with (a real process's exit codes: test_sweep_faults)."""
    from helpers.cli import in_process

    return lambda *args: in_process(*args, cwd=tmp_path)


@pytest.mark.slow
def test_parseval_time_and_frequency_domain_indices_agree_within_1pct(fmus):
    """Eq. 11 from a co-simulated run equals Eq. 12 on the same input and weighting: the input
    F_h = A exp(-t/tau) is the impulse response of the weight w1 = 1/(tau s + 1), up to A tau."""
    tau, amplitude = 1.0 / (2 * np.pi * 60.0), 1.0
    for scenario in ("paper-typical", "paper-proposed"):
        force, v_h = exponential_response(scenario, tau, amplitude, stop_time=10.0,
                                          base=["plant.load=0"])
        p = loop_params(scenario)
        j_time = index_time_domain(p, force, v_h)
        j_freq = index_parseval(p, amplitude, tau)
        assert j_time == pytest.approx(j_freq, rel=0.01)
        if p.Bc > 0:  # the paper's reading Yv = s/(Bc s), which is 1/Bc at every frequency
            j_time = index_time_domain(p, force, v_h, reading="paper")
            j_freq = index_parseval(p, amplitude, tau, reading="paper")
            assert np.isfinite(j_freq) and j_time == pytest.approx(j_freq, rel=0.01)
    assert index_parseval(LoopParams(Bc=0.0), amplitude, tau, reading="paper") == np.inf


def test_continuous_eq10_approximates_the_sampled_loop_below_nyquist():
    """Eq. 10 models the ZOH as a continuous lag; the sampled loop differs by a few percent at
    50 rad/s and agrees at low frequency."""
    p = LoopParams(Bc=3.0)
    w = np.array([1.0, 10.0, 50.0])
    ratio = continuous_admittance(p, w) / sampled_data_admittance(p, w)
    np.testing.assert_array_less(np.abs(ratio - 1), [1e-3, 0.02, 0.05])


def test_typical_scheme_resonance_and_controller_damping():
    """Fig. 9 vs 14: the typical scheme has a resonance peak; Bc = 3 lowers it."""
    w = np.linspace(1.0, 100.0, 2000)
    typical = np.abs(sampled_data_admittance(LoopParams(), w))
    proposed = np.abs(sampled_data_admittance(LoopParams(Bc=3.0, dob=True), w))
    peak = w[np.argmax(typical)]
    assert 16.0 < peak < 18.5  # sqrt(K/m) = 17.4 rad/s, not the paper's "around 10 rad/s"
    assert typical.max() > 2.0 * proposed.max()


def test_literal_eq12_index_has_no_interior_minimum_in_bc():
    """With Yv = s/(Bs + K), w1 a 60 Hz low-pass and the paper's numbers, J(Bc) only falls
    slowly with Bc over 0..10: no minimum at Bc = 3 (reported, not tuned)."""
    values = [index_frequency_domain(LoopParams(Bc=bc)) for bc in (0.0, 1.0, 3.0, 5.0, 10.0)]
    assert all(a > b for a, b in zip(values, values[1:]))


def test_reset_instances_give_a_fresh_runs_results(fmus):
    """A pool's instances, reset between runs, give bit-identical results to fresh ones."""
    from orchestrator import prepare
    from orchestrator.core.master import simulate
    from orchestrator.core.pool import InstancePool

    def final(assignments, pool=None):
        return simulate(prepare("paper-proposed", assignments, stop_time=1.0), [],
                        pool=pool).final

    fresh = final(["wall.K=500", "controller.Bc=2"])
    pool = InstancePool()
    try:
        final(["wall.K=500", "controller.Bc=2"], pool)
        final(["wall.K=900", "dob.cutoff=60"], pool)  # other parameters in between
        again = final(["wall.K=500", "controller.Bc=2"], pool)
        assert pool._made == 6  # one instance per component, reused by all three runs
    finally:
        pool.close()
    assert again == fresh


def test_sweep_cli_writes_the_table(command, tmp_path):
    out = tmp_path / "t.csv"
    proc = command("sweep", "paper-typical", "--set-grid", "wall.K=200,400", "--stop-time", "3",
                   "-j", "1", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    lines = out.read_text().splitlines()
    assert lines[0].startswith("wall.K,stable,force_error_N,overshoot,peak_admittance,J")
    assert len(lines) == 3
    bad = command("sweep", "--set-grid", "wall.K=1:2")
    assert bad.returncode == 2 and "--set-grid" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.parametrize("axis, message", [
    ("wall.K=a:b:c", "expected START:STOP:COUNT, two numbers and an integer"),
    ("wall.K=1:2:3:4", "expected START:STOP:COUNT, two numbers and an integer"),
    ("wall.K=1:2:0", "COUNT must be at least 1"),
])
def test_a_bad_grid_axis_is_one_line_that_quotes_it(command, axis, message):
    proc = command("sweep", "--set-grid", axis)
    assert proc.returncode == 2
    # (as typed: rich would print ":b:" as an emoji)
    assert proc.stderr.strip() == f"hapticfmu: error: --set-grid {axis}: {message}"


def test_sweep_records_each_point_on_request(command, tmp_path):
    from hapticfmu.results import read

    mcaps = tmp_path / "points"
    proc = command("sweep", "paper-typical", "--set-grid", "wall.K=200,400", "--stop-time",
                   "1", "-j", "2", "--mcap-dir", str(mcaps))
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in mcaps.iterdir()) == ["wall.K_200.0.mcap", "wall.K_400.0.mcap"]
    for k in (200.0, 400.0):
        rec = read(mcaps / f"wall.K_{k}.mcap")
        assert len(rec.time) == 1001 and rec.time[-1] == pytest.approx(1.0)
        # F = -K (x - x_w) on the wall: each file holds its own point's stiffness
        x, f = rec["plant.x"][-1], rec["wall.F"][-1]
        assert f == pytest.approx(-k * x - 1.0 * rec["plant.v"][-1], rel=1e-6, abs=1e-9)
    blocked = tmp_path / "file"
    blocked.write_text("")
    bad = command("sweep", "paper-typical", "--set-grid", "wall.K=200,400", "--mcap-dir",
                  str(blocked / "sub"))
    assert bad.returncode == 2 and "--mcap-dir" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
def test_stability_boundary_cosim_agrees_with_poles_and_passivity_lies_inside(fmus):
    """Colgate & Brown's Z-width for the 1-DOF device: over K for B = 0, 0.5, 1 the first
    unstable co-simulation is the first grid K past the exact discrete-pole boundary, and the
    passivity boundary for the map's own (sampled) velocity, 2b/T whatever B, never exceeds
    it."""
    from dataclasses import replace

    from hapticfmu.analysis.stability import pole_boundary
    from orchestrator.studies.stability import stability_map

    grid = np.arange(2000.0, 6001.0, 200.0)
    base = loop_params("paper-typical", ["plant.load=0"])
    for B in (0.0, 0.5, 1.0):
        # the grid's K from 600 N/m under the exact boundary to 400 over it, not all 21 of
        # them: the first K must be stable, the edge found within, or the test fails
        pole = pole_boundary(replace(base, B=B))
        Ks = grid[(grid > pole - 700.0) & (grid < pole + 500.0)].tolist()
        [b] = stability_map("paper-typical", base, Ks, [B], assignments=["plant.load=0"],
                            stop_time=1.0, jobs=2)
        assert b.cosim_stable_K < b.pole_K <= b.cosim_unstable_K, b
        assert b.cosim_unstable_K - b.cosim_stable_K == pytest.approx(200.0)
        assert b.passivity_K <= b.pole_K
        assert b.passivity_K == pytest.approx(2.0 * base.b / base.T, rel=1e-9)


def test_optimize_cli_reports_the_curve_and_its_minimizers(command):
    proc = command("optimize", "--points", "3", "--no-cosim")
    assert proc.returncode == 0, proc.stderr
    # J falls all the way to Bc = 10: the minimum is that end, printed as 10 (not 9.996)
    assert "minimum of Eq. 12 (continuous Yt): controller.Bc = 10, J =" in proc.stdout
    assert "the end of the range: no interior minimum" in proc.stdout
    assert "a flat curve: J varies by" in proc.stdout  # well under 1 % over 0..10
    assert "co-sim" not in proc.stdout and "nan" not in proc.stdout  # no empty columns


def test_optimize_in_the_papers_reading_over_a_range_holding_bc_zero(command):
    """Yv = s/(Bc s) as printed is improper at Bc = 0: J is infinite there, not a traceback,
    and finite (falling) above it."""
    proc = command("optimize", "--reading", "paper", "--points", "3", "--no-cosim")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    cells = [[c.strip() for c in line.strip("│ ").split("│")]
             for line in proc.stdout.splitlines() if line.startswith("│")]
    rows = {row[0]: row[1:] for row in cells}
    # Eq. 12 twice, the dB mismatch with Yv = s/0, and the position ISE twice (x_v never
    # settles with Kc = 0)
    assert rows["0"] == ["inf"] * 5
    assert float(rows["10"][1]) < float(rows["5"][1]) < np.inf
    assert "minimum of Eq. 12 (sampled-data Yt): controller.Bc = 10" in proc.stdout


@pytest.mark.parametrize("B", [0.0, 0.5, 1.0])
def test_the_passivity_boundary_for_each_velocity_estimate(B):
    """Colgate & Schenkel: K < 2(b - |B|)/T with the backward difference of position; with
    the sampled velocity the damping drops out at Nyquist, K < 2b/T."""
    from dataclasses import replace

    from hapticfmu.analysis.passivity import colgate_schenkel_margin, passivity_boundary

    p = LoopParams(B=B)
    for backward_difference, expected in ((True, 2 * (p.b - B) / p.T), (False, 2 * p.b / p.T)):
        K = passivity_boundary(p, backward_difference)
        assert K == pytest.approx(expected, rel=1e-9)
        assert colgate_schenkel_margin(replace(p, K=0.99 * K), backward_difference) > 0
        assert colgate_schenkel_margin(replace(p, K=1.01 * K), backward_difference) < 0


@pytest.mark.slow
@pytest.mark.parametrize("scenario, bc", [("paper-typical", 0.0), ("paper-proposed", 3.0)])
@pytest.mark.parametrize("filtered", [False, True], ids=["sampled-v", "backward-difference"])
def test_energy_test_through_fmus_agrees_with_the_passivity_condition(fmus, scenario, bc,
                                                                      filtered):
    from hapticfmu.analysis.passivity import colgate_schenkel_margin, energy_per_cycle
    from orchestrator.studies.passivity import energy_test

    extra = ["wall.velocity_from_position=true",
             "controller.velocity_from_position=true"] if filtered else []
    # 20 cycles of each are a whole number of 1 ms steps, so the balance is exact
    omegas = [2 * np.pi / (n * 1e-3) for n in (600, 20, 6, 3, 2.5)]
    measured = energy_test(scenario, omegas, extra)
    p = LoopParams(Bc=bc)
    for r in measured:  # each cycle's energy is the exact sampled-data prediction
        assert r.energy_per_cycle == pytest.approx(
            energy_per_cycle(p, filtered, r.omega, 1e-3), rel=1e-6)
    passive_by_test = min(r.energy_per_cycle for r in measured) >= 0.0
    passive_by_condition = colgate_schenkel_margin(p, filtered) >= 0.0
    assert passive_by_test == passive_by_condition
    # the paper's proposed Bc = 3 with an encoder (backward difference) velocity is active
    assert passive_by_test == (not (bc == 3.0 and filtered))


def test_reproduce_writes_every_figure_and_the_report(reproduced):
    for n in (9, 10, 11, 12, 13, 14):
        (png,) = reproduced.glob(f"fig{n}_*.png")
        assert png.read_bytes()[:4] == b"\x89PNG"
    report = (reproduced / "report.md").read_text()
    assert "| paper-typical | 1.5000 | 1.5 |" in report
    assert "| paper-proposed | 2.0000 | 2.0 |" in report
    assert "17.4" in report and "no interior minimum" in report
    assert "| paper-proposed | backward difference | not passive: " in report
    assert "| paper-proposed | sampled v | passive: K < 2b/T |" in report
    assert "| NO |" not in report  # energy test and condition agree everywhere


@pytest.mark.slow
@pytest.mark.parametrize("scenario, extra, master", [
    ("paper-proposed", ["wall.velocity_from_position=true",
                        "controller.velocity_from_position=true",
                        "dob.velocity_from_position=true"], None),
    ("paper-typical", [], "jacobi"),
    ("paper-typical", ["controller.Bc=3"], "jacobi"),
], ids=["backward-difference", "jacobi", "jacobi-controller"])
def test_empirical_admittance_matches_for_velocity_filtering_and_jacobi(fmus, scenario, extra,
                                                                         master):
    omegas = [3.0, 17.0, 100.0, 500.0]
    measured = measure_admittance(scenario, omegas, extra, master=master)
    exact = sampled_data_admittance(loop_params(scenario, extra, master), np.array(omegas))
    np.testing.assert_array_less(np.abs(np.abs(measured) / np.abs(exact) - 1), 0.01)
    np.testing.assert_array_less(np.abs(np.degrees(np.angle(measured / exact))), 1.0)
    if master == "jacobi":  # and it is not the Gauss-Seidel loop
        gs = sampled_data_admittance(loop_params(scenario, extra), np.array(omegas))
        assert np.max(np.abs(gs / exact - 1)) > 0.01


@pytest.fixture(scope="module")
def dask_scheduler(fmus):
    """The address of a running Dask cluster of two worker processes, for the two tests below:
    their sweeps need a cluster but are not about starting one (each start is ~5 s). Started
    after the FMUs (the workers inherit the cache), closed with the module."""
    import logging

    from distributed import Client, LocalCluster

    from orchestrator.studies.sweep_dask import _exit_without_teardown

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                      silence_logs=logging.CRITICAL) as cluster:  # (HTTP off 8787: see sweep_dask)
        yield cluster.scheduler_address
        with Client(cluster) as client:  # its workers end as a sweep's own cluster's do
            client.run(_exit_without_teardown)


@pytest.mark.slow  # a Dask cluster's processes
@pytest.mark.xdist_group("dask")  # one worker, one cluster
def test_a_sweep_is_identical_serial_processes_and_dask(dask_scheduler):
    """Four points, two to each worker (16 gave the same): the order and the values of the
    table do not depend on where a point ran. (The cluster a sweep starts for itself: the
    tests of a killed and an interrupted Dask sweep, tests/integration/test_sweep_faults.py.)"""
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    points = grid_points(["wall.K=200:800:2", "controller.Bc=0,3"])
    assert len(points) == 4
    job = SweepJob("paper-proposed", stop_time=2.0)  # (the overshoot has peaked by then)
    serial = run_sweep(job, points, jobs=1)
    processes = run_sweep(job, points, jobs=2)
    dask = run_sweep(job, points, executor="dask", scheduler=dask_scheduler)
    for a, b, c in zip(serial, processes, dask, strict=True):
        assert a.point == b.point == c.point
        assert a.metrics == pytest.approx(b.metrics, nan_ok=True, rel=0, abs=0)
        assert a.metrics == pytest.approx(c.metrics, nan_ok=True, rel=0, abs=0)
    # Bc = 3 damps the overshoot at both stiffnesses
    by = {tuple(r.point.assignments): r.metrics for r in serial}
    for K in ("200.0", "800.0"):
        assert by[(f"wall.K={K}", "controller.Bc=3.0")]["overshoot"] < \
            by[(f"wall.K={K}", "controller.Bc=0.0")]["overshoot"]


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_the_sweep_command_on_a_running_dask_cluster(dask_scheduler, tmp_path):
    """--scheduler: the points go to a cluster the command did not start, and record to its
    workers' file system; the table is the serial one. (The command line's function in this
    process: what it prints and writes; its exit codes from a real process are
    test_sweep_faults'.)"""
    import csv

    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    from helpers.cli import in_process

    table, recordings = tmp_path / "sweep.csv", tmp_path / "points"
    proc = in_process("sweep", "paper-typical", "--set-grid", "wall.K=200,400", "--stop-time",
                      "1", "--executor", "dask", "--scheduler", dask_scheduler, "-o",
                      str(table), "--mcap-dir", str(recordings))
    assert proc.returncode == 0, proc.stderr
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    serial = run_sweep(SweepJob("paper-typical", stop_time=1.0), grid_points(["wall.K=200,400"]))
    for row, expected in zip(rows, serial, strict=True):
        for metric, value in expected.metrics.items():
            assert float(row[metric]) == pytest.approx(value, rel=1e-15, nan_ok=True)
    assert sorted(p.name for p in recordings.iterdir()) == ["wall.K_200.0.mcap",
                                                            "wall.K_400.0.mcap"]


@pytest.mark.parametrize("assignments, stop_time, stable", [
    # a lightly damped step response whose quarters of the run are shorter than its period
    (("wall.K=371.4",), 0.5, True),
    (("wall.K=371.4",), 0.3, True),
    # a resonance building up to its steady amplitude, not growing without bound
    (("operator.waveform=1", "operator.omega=17.44"), 3.0, True),
    # past the Z-width boundary, 2(b + B)/T = 3132 N/m for B = 0: growing from the start
    (("plant.load=0", "wall.K=3000", "wall.B=0"), 1.0, True),
    (("plant.load=0", "wall.K=3400", "wall.B=0"), 1.0, False),
    # negative total damping: the velocity runs away without oscillating
    (("wall.K=0", "wall.B=-3"), 2.0, False),
])
def test_the_sweeps_stability_metric_on_short_runs(fmus, assignments, stop_time, stable):
    from orchestrator.studies.sweep import Point, SweepJob, run_sweep

    [result] = run_sweep(SweepJob("paper-typical", stop_time=stop_time), [Point(assignments)])
    assert result.metrics["stable"] == float(stable)
