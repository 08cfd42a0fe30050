"""The compiled plant6 kernel against its numpy reference, and in the built FMU."""

from __future__ import annotations

import ctypes
import dataclasses
import zipfile

import numpy as np
import pytest

from hapticfmu.models import plant6_kernel
from hapticfmu.models.plant6 import Plant6DOF, Plant6DOFParams
from orchestrator.supply.build import compile_kernel

RNG = np.random.default_rng(11)
WORKSPACE = np.array([0.02, 0.02, 0.02, 0.15, 0.15, 0.15])


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    path = compile_kernel(plant6_kernel, tmp_path_factory.mktemp("kernel") / "k.so")
    if path is None:
        pytest.skip("no C compiler")
    return plant6_kernel.Kernel(path)


def _pair(kernel, **changes):
    params = dataclasses.replace(Plant6DOFParams(), **changes)
    return Plant6DOF(params, kernel=None), Plant6DOF(params, kernel=kernel)


def test_terms_equal_the_numpy_model(kernel):
    reference = Plant6DOF(Plant6DOFParams(), kernel=None).device
    compiled = _pair(kernel)[1]._engine
    buffers = [np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros((6, 6)), np.zeros(6),
               np.zeros(6)]
    double_p = ctypes.POINTER(ctypes.c_double)
    ptr = lambda a: a.ctypes.data_as(double_p)  # noqa: E731
    for _ in range(50):
        q = RNG.uniform(-1, 1, 6) * WORKSPACE
        qd = RNG.uniform(-1, 1, 6) * np.array([0.2, 0.2, 0.2, 2.0, 2.0, 2.0])
        status = kernel.terms(compiled._device, ptr(q), ptr(qd), *map(ptr, buffers))
        assert status == 0
        t = reference.terms(q, qd)
        for got, want in zip(buffers, (t.M, t.V, t.G, t.J, t.lengths, t.length_rates)):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("changes", [
    {}, {"f_coulomb": 0.3}, {"x0_x": 0.01, "x0_rx": 0.05, "v0_ry": 0.3, "v0_z": 0.02},
    {"internal_step": 3e-4}])
def test_trajectories_equal_the_numpy_model(kernel, changes):
    numpy_plant, c_plant = _pair(kernel, **changes)
    assert (numpy_plant.backend, c_plant.backend) == ("numpy", "c")
    u = np.zeros(12)
    for k in range(500):  # 0.5 s of a pushed, gravity-loaded device (~cm of motion)
        u[:6] = 0.1 * np.sin(k * 1e-3 * np.arange(1, 7) * 7.0)
        u[6] = 2.0
        numpy_plant.advance(k * 1e-3, 1e-3, u)
        c_plant.advance(k * 1e-3, 1e-3, u)
    np.testing.assert_allclose(c_plant.outputs(0.5, u), numpy_plant.outputs(0.5, u),
                               rtol=1e-11, atol=1e-12)


def test_a_pose_that_is_not_a_number_is_an_error_naming_it(kernel):
    with pytest.raises(plant6_kernel.KernelError,
                       match=r"plant6: a leg length is zero or not a number at pose \[nan"):
        _pair(kernel, x0_x=float("nan"))


def test_a_diverging_step_is_an_error_not_a_silent_nan(kernel):
    c_plant = _pair(kernel)[1]
    with pytest.raises(plant6_kernel.KernelError, match=r"plant6: .* in the step from pose"):
        c_plant.advance(0.0, 1e-3, [1e308] * 6 + [1e308] * 6)
    assert np.isfinite(c_plant.q).all()  # the state before the failed step is kept


def test_the_plant6_fmu_ships_the_kernel(fmus):
    names = zipfile.ZipFile(fmus["plant6"]).namelist()
    assert f"resources/hapticfmu/models/{plant6_kernel.LIBRARY.name}" in names
