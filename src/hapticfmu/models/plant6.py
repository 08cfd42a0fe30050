"""The 6-DOF parallel haptic device of Eq. 1-4: a Stewart–Gough platform (see :mod:`.stewart`)."""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..signals import Signal, param
from . import plant6_kernel
from .axis_names import AXES, HOME_DAMPING, HOME_MASS, axis_unit
from .stewart_layout import Geometry, MassProperties, joint_coordinates


def axis_params(prefix: str, unit: str, what: str, defaults: dict[str, float], **limits):
    """Six dataclass fields ``prefix_x .. prefix_rz``, for ``dataclasses.make_dataclass``."""
    return [(f"{prefix}_{a}", float, param(defaults[a], axis_unit(unit, a),
                                           f"{what}, axis {a}", **limits)) for a in AXES]


@dataclass(frozen=True)
class _DeviceParams:
    base_radius: float = param(0.15, "m", "Radius of the base joint circle", min=1e-6)
    platform_radius: float = param(0.10, "m", "Radius of the platform joint circle", min=1e-6)
    base_half_angle: float = param(0.174533, "rad", "Half angle between a base joint pair",
                                   min=0.0, max=1.0)
    platform_half_angle: float = param(0.174533, "rad",
                                       "Half angle between a platform joint pair", min=0.0,
                                       max=1.0)
    home_height: float = param(0.10, "m", "Platform height above the base at the home pose",
                               min=1e-6)
    platform_mass: float = param(0.456082, "kg", "Platform and handle mass", min=1e-9)
    I_xx: float = param(8e-4, "kg.m2", "Platform principal inertia about its x axis", min=1e-12)
    I_yy: float = param(8e-4, "kg.m2", "Platform principal inertia about its y axis", min=1e-12)
    I_zz: float = param(1.2e-3, "kg.m2", "Platform principal inertia about its z axis",
                        min=1e-12)
    com_z: float = param(0.01, "m", "Platform centre of mass above the platform origin")
    piston_mass: float = param(0.02, "kg", "Piston mass of each leg, at the platform joint",
                               min=0.0)
    cylinder_mass: float = param(0.04, "kg", "Cylinder mass of each leg", min=0.0)
    cylinder_offset: float = param(0.03, "m", "Cylinder mass distance from the base joint",
                                   min=0.0)
    actuator_mass: float = param(0.05, "kg", "Reflected actuator inertia along each leg",
                                 min=0.0)
    b_leg: float = param(1.070396, "N.s/m", "Viscous friction of each prismatic actuator",
                         min=0.0)
    f_coulomb: float = param(0.0, "N", "Coulomb friction of each actuator", min=0.0)
    v_coulomb: float = param(0.002, "m/s", "Leg speed at which tanh friction reaches 76 %",
                             min=1e-9)
    g_x: float = param(-0.81294, "m/s2", "Gravity along base x (the base is tilted 4.75 deg)")
    g_y: float = param(0.0, "m/s2", "Gravity along base y")
    g_z: float = param(-9.776258, "m/s2", "Gravity along base z")
    internal_step: float = param(1e-3, "s", "Largest RK4 sub-step inside a communication step",
                                 min=1e-7)


# Plus the initial pose and twist, and the nominal M-bar, B-bar of Eq. 3 for the F_xd output
# (made at import: the code below types its instances by their base, _DeviceParams).
Plant6DOFParams = dataclasses.make_dataclass(
    "Plant6DOFParams",
    axis_params("x0", "m", "Initial pose", dict.fromkeys(AXES, 0.0))
    + axis_params("v0", "m/s", "Initial twist (pose rates)", dict.fromkeys(AXES, 0.0))
    + axis_params("M_n", "kg", "Nominal mass M-bar of Eq. 3 (F_xd output)", HOME_MASS,
                  min=1e-12)
    + axis_params("B_n", "N.s/m", "Nominal damping B-bar of Eq. 3 (F_xd output)",
                  HOME_DAMPING, min=0.0),
    bases=(_DeviceParams,), frozen=True, namespace={"__module__": __name__})


def geometry_and_masses(p: _DeviceParams) -> tuple[Geometry, MassProperties]:
    return (Geometry(p.base_radius, p.platform_radius, p.base_half_angle, p.platform_half_angle,
                     p.home_height),
            MassProperties(p.platform_mass, (p.I_xx, p.I_yy, p.I_zz), (0.0, 0.0, p.com_z),
                           p.piston_mass, p.cylinder_mass, p.cylinder_offset, p.actuator_mass))


def device(p: _DeviceParams):
    """The numpy reference model (:class:`.stewart.StewartGough`) of these parameters."""
    from .stewart import StewartGough

    return StewartGough(*geometry_and_masses(p), (p.g_x, p.g_y, p.g_z))


def _axis_signals(name: str, causality, unit: str, what: str) -> tuple[Signal, ...]:
    return tuple(Signal(f"{name}_{a}", causality, axis_unit(unit, a), f"{what}, axis {a}")
                 for a in AXES)


AUTO = "auto"


class Plant6DOF:
    """The Stewart–Gough device, F_a + F_h = M_x q'' + V_x + G_x + B_x q' + H_x (Eq. 2).

    State (q, q') integrated by classical RK4 with equal sub-steps no longer than
    ``internal_step`` (the inputs are held over the step, so RK4 sees a smooth right-hand side;
    Coulomb friction is tanh-regularized for the same reason). RK4 is fourth order and its error
    at 1 ms is far below the sampled-data effects under study; a step of 2h and two steps of h
    run the identical sub-step sequence whenever 2h and h are multiples of ``internal_step``.
    Four evaluations of Eq. 2's terms a step: the state's own, made for the outputs, is reused
    by the first stage.

    B_x = b_leg J^T J and H_x = J^T f_c tanh(l'/v_s) come from the actuators. F_xd (Eq. 4,
    extended by (B_x - B-bar) q' since B_x is configuration dependent too) is reported at the
    end of each step with the inputs held over it; a DOB's d_hat estimates -F_xd.

    Two implementations of the same arithmetic: the C kernel (``kernel``, by default the one
    compiled into the FMU, see :mod:`.plant6_kernel`) and the numpy reference (``kernel=None``,
    or when no kernel was compiled). ``backend`` says which one runs.
    """

    Params = Plant6DOFParams
    KERNEL = plant6_kernel  # compiled into the FMU by the build
    DESCRIPTION = "6-DOF Stewart-Gough haptic device (Eq. 1-4): pose, twist, legs, F_xd"
    STATE = ("_y", "_engine")  # the outputs at the current state, and the engine's own
    INPUTS = (_axis_signals("F_a", "input", "N", "Actuator wrench after the DAC")
              + _axis_signals("F_h", "input", "N", "Wrench the human applies to the handle"))
    OUTPUTS = (_axis_signals("x", "output", "m", "Handle pose from home")
               + _axis_signals("v", "output", "m/s", "Handle twist (pose rates)")
               + tuple(Signal(f"l_{i}", "output", "m", f"Length of leg {i}")
                       for i in range(1, 7))
               + _axis_signals("F_xd", "output", "N", "Equivalent disturbance of Eq. 4"))

    def __init__(self, params: _DeviceParams, kernel=AUTO) -> None:
        self.p = params
        if kernel == AUTO:
            kernel = plant6_kernel.shipped()
        elif isinstance(kernel, (str, Path)):
            kernel = plant6_kernel.Kernel(Path(kernel))
        self._engine = _NumpyEngine(params) if kernel is None else _CompiledEngine(params, kernel)
        self.backend = "numpy" if kernel is None else "c"
        self.reset(0.0)

    @functools.cached_property
    def _reference(self) -> _NumpyEngine:
        engine = self._engine
        return engine if isinstance(engine, _NumpyEngine) else _NumpyEngine(self.p)

    @property
    def device(self):
        """The numpy reference model of this device (kinematics, terms, energies)."""
        return self._reference.device

    @property
    def q(self):
        return self._engine.q

    @property
    def qd(self):
        return self._engine.qd

    def reset(self, t0: float) -> None:
        p = self.p
        self._y = self._engine.reset([getattr(p, f"x0_{a}") for a in AXES],
                                     [getattr(p, f"v0_{a}") for a in AXES])

    def outputs(self, t: float, u: Sequence[float]) -> Sequence[float]:
        return self._y

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        n = max(1, math.ceil(dt / self.p.internal_step - 1e-9))
        force = [u[i] + u[i + 6] for i in range(6)]
        self._y = self._engine.advance(force, dt, n)

    def acceleration(self, q, qd, force):
        """q'' under the applied generalized force by the numpy reference, and its terms."""
        return self._reference.acceleration(q, qd, force)


class _NumpyEngine:
    """The reference: Eq. 2's terms from :class:`.stewart.StewartGough`, RK4 in numpy."""

    STATE = ("q", "qd", "_force")  # _state_terms follows from them (state_restored)

    def __init__(self, params: _DeviceParams) -> None:
        import numpy as np

        self.np = np
        self.p = params
        self.device = device(params)
        self._M_n = np.array([getattr(params, f"M_n_{a}") for a in AXES])
        self._B_n = np.array([getattr(params, f"B_n_{a}") for a in AXES])

    def reset(self, q0, qd0):
        self.q, self.qd = self.np.array(q0, dtype=float), self.np.array(qd0, dtype=float)
        self._force = self.np.zeros(6)
        return self._outputs()

    def state_restored(self) -> None:
        self._outputs()

    def _passive(self, q, qd):
        """Eq. 2's terms at (q, q') and the force-free side V + G + J^T f_legs: q'' needs only
        the applied force on top, so a state's terms serve every force held at it."""
        t = self.device.terms(q, qd)
        p = self.p
        leg_force = p.b_leg * t.length_rates
        if p.f_coulomb > 0.0:
            leg_force = leg_force + p.f_coulomb * self.np.tanh(t.length_rates / p.v_coulomb)
        return t, t.V + t.G + t.J.T @ leg_force

    def acceleration(self, q, qd, force):
        t, passive = self._passive(q, qd)
        return self.np.linalg.solve(t.M, force - passive), t

    def _outputs(self):
        # Kept for the next step's first RK4 stage, which starts from this state.
        self._state_terms = t, passive = self._passive(self.q, self.qd)
        qdd = self.np.linalg.solve(t.M, self._force - passive)
        f_xd = self._force - self._M_n * qdd - self._B_n * self.qd
        return (*self.q.tolist(), *self.qd.tolist(), *t.lengths.tolist(), *f_xd.tolist())

    def advance(self, force, dt: float, n: int):
        force = self.np.array(force)
        h = dt / n
        q, qd = self.q, self.qd
        accel = self.acceleration
        for i in range(n):
            if i == 0:
                terms, passive = self._state_terms
                a1 = self.np.linalg.solve(terms.M, force - passive)
            else:
                a1 = accel(q, qd, force)[0]
            q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
            a2 = accel(q2, v2, force)[0]
            q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
            a3 = accel(q3, v3, force)[0]
            q4, v4 = q + h * v3, qd + h * a3
            a4 = accel(q4, v4, force)[0]
            q = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.q, self.qd, self._force = q, qd, force
        return self._outputs()


class _CompiledEngine:
    """The same step in C (plant6_kernel.c); holds the kernel's Device and State structs."""

    # The kernel's State (pose, twist, the last force, M and the passive terms at the pose,
    # the outputs), restored in place: the kernel is handed its address. _force is the
    # argument buffer, kept so a restored engine is the saved one to the byte.
    STATE = ("state", "_force")

    def __init__(self, params: _DeviceParams, kernel: plant6_kernel.Kernel) -> None:
        geometry, masses = geometry_and_masses(params)
        base, anchors = joint_coordinates(geometry)
        d = plant6_kernel.Device()
        for i in range(6):
            d.base[i][:], d.anchor[i][:] = base[i], anchors[i]
        d.home_height = geometry.home_height
        d.gravity[:] = (params.g_x, params.g_y, params.g_z)
        d.platform_mass = masses.platform_mass
        d.inertia[:], d.com[:] = masses.platform_inertia, masses.platform_com
        for name in ("piston_mass", "cylinder_mass", "cylinder_offset", "actuator_mass"):
            setattr(d, name, getattr(masses, name))
        for name in ("b_leg", "f_coulomb", "v_coulomb"):
            setattr(d, name, getattr(params, name))
        d.M_n[:] = [getattr(params, f"M_n_{a}") for a in AXES]
        d.B_n[:] = [getattr(params, f"B_n_{a}") for a in AXES]
        self.kernel = kernel
        self.state = plant6_kernel.State()
        self._force = (ctypes.c_double * 6)()
        self._device, self._state = ctypes.byref(d), ctypes.byref(self.state)
        self._keep = d  # byref does not keep the struct alive

    @property
    def q(self):
        return self.state.q[:]

    @property
    def qd(self):
        return self.state.qd[:]

    def _check(self, status: int, where: str) -> None:
        if status:
            problem = plant6_kernel.ERRORS.get(status, f"error {status}")
            pose = [round(v, 6) for v in self.state.q]
            raise plant6_kernel.KernelError(f"plant6: {problem} {where} {pose}")

    def reset(self, q0, qd0):
        self.state.q[:], self.state.qd[:] = q0, qd0
        self._check(self.kernel.reset(self._device, self._state), "at pose")
        return self.state.out[:]

    def advance(self, force, dt: float, n: int):
        self._force[:] = force
        self._check(self.kernel.advance(self._device, self._state, self._force, dt, n),
                    "in the step from pose")
        return self.state.out[:]
