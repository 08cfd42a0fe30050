"""Time-domain passivity: a passivity observer and controller (Hannaford & Ryu, "Time-domain
passivity control of haptic interfaces", IEEE Trans. Robotics and Automation 18(1), 2002), or
energy bounding (Kim & Ryu, ICRA 2004), between the device and the virtual environment.

The component sits on the device's port of the environment: it reads the device's motion and
the environment's force F_env and gives the force F the device is commanded. The velocity is
common to both sides (impedance causality), so the controller is a variable damper,
F = F_env - alpha v.

The observer. The force computed at t_k is held over [t_k, t_k+1), so the work the device does
on the display over that step is exactly -F_k (x_k+1 - x_k): from the position samples the
observer knows the port's energy W_n through t_n without error (Ryu, Kim & Hannaford 2004 pair
the force of the step before with the motion that followed, for the same reason; F_k v_k T
against the sampled velocity misses the ZOH's own activity and sees a passive wall while the
loop diverges). The observed energy adds the step about to be held, predicted from the
velocity: E_n = W_n - F_n v_n T. With energy bounding it also adds what the device's own
damping b dissipates at least over each step, b (x_k+1 - x_k)^2 / T (straight-line motion
dissipates least), so the display may give back exactly what the mechanism absorbs.

The controller adds the least damping that keeps E_n >= 0: alpha = -E_raw / (T v_n^2) where
the uncorrected E_raw is negative, 0 otherwise. Its artefacts have the usual remedies:
``alpha_max`` bounds the damping (the PC's force impulses when v is small; a damping past
about 2m/T destabilizes the sampled loop itself), ``v_min`` leaves the PC idle at velocities
whose estimate is noise, and ``E_max`` caps the energy stored (a reservoir filled by a long
dissipative contact otherwise lets the environment be active for as long). With either of
the first two acting, E may go below 0 and the deficit is carried to the next steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .base import SAMPLED_POSITION, SAMPLED_VELOCITY, VelocityEstimate, velocity_option

OFF, OBSERVER_CONTROLLER, ENERGY_BOUNDING = 0, 1, 2


@dataclass(frozen=True)
class PassivityControlParams:
    mode: int = param(1, "1", "0 off (F = F_env, the observer still observes), 1 passivity "
                      "observer/controller, 2 energy bounding", min=0, max=2)
    b_device: float = param(1.566, "N.s/m", "Energy bounding: the device's physical damping, "
                            "whose least dissipation per step the display may give back",
                            min=0.0)
    alpha_max: float = param(0.0, "N.s/m", "Largest damping the controller adds; 0 is no "
                             "limit", min=0.0, tunable=True)
    v_min: float = param(0.0, "m/s", "The controller acts only where |v| > v_min", min=0.0,
                         tunable=True)
    E_max: float = param(0.0, "J", "Cap on the observed energy stored; 0 is no cap", min=0.0,
                         tunable=True)
    velocity_from_position: bool = velocity_option()


class PassivityControl:
    """Inputs: the device's sampled motion and the environment's force on the device; outputs:
    the force to command, the observed energy and the damping the controller adds."""

    Params = PassivityControlParams
    DESCRIPTION = "Passivity observer/controller or energy bounding between device and wall"
    INPUTS = (
        SAMPLED_POSITION,
        SAMPLED_VELOCITY,
        Signal("F_env", "input", "N", "Force of the virtual environment on the device"),
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Force on the device: F_env less the controller's damping",
               depends_on=("x", "v", "F_env")),
        Signal("E", "output", "J", "Observed energy: the port's work through t_k, the step "
               "ahead predicted (and, energy bounding, the device's least dissipation)",
               depends_on=("x", "v", "F_env")),
        Signal("alpha", "output", "N.s/m", "Damping the controller adds at t_k",
               depends_on=("x", "v", "F_env")),
    )

    # _stored: the observed energy through t_k (work and, energy bounding, dissipation);
    # _x_last, _f_last: the sample and the force held since, whose work the next x gives;
    # _h: that step's length (0 before the first step)
    STATE = ("_velocity", "_stored", "_x_last", "_f_last", "_h")

    def __init__(self, params: PassivityControlParams) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position)
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self._stored = 0.0
        self._x_last = 0.0
        self._f_last = 0.0
        self._h = 0.0
        self._velocity.reset()

    def retune(self, params: PassivityControlParams) -> None:
        """New limits from the next sample on; the energy stored is kept."""
        self.p = params

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def observe(self, u: Sequence[float]) -> tuple[float, float, float]:
        """The observer alone: (the energy through t_k, the velocity estimate v_k, the last
        step's length h), before the controller (:mod:`.passivity_control6` sums the axes')."""
        x = u[0]
        p, h = self.p, self._h
        stored = self._stored
        if h > 0.0:  # the step just ended: the held force's work, and the damping's share
            dx = x - self._x_last
            stored -= self._f_last * dx
            if p.mode == ENERGY_BOUNDING:
                stored += p.b_device * dx * dx / h
        if p.E_max > 0.0:
            stored = min(stored, p.E_max)
        return stored, self._velocity.value(x, u[1]), h

    def evaluate(self, t: float, u: Sequence[float]
                 ) -> tuple[tuple[float, ...], tuple[float, float]]:
        """The outputs, and (the energy through t_k, the force) that ``commit`` keeps."""
        stored, v, h = self.observe(u)
        p, f_env = self.p, u[2]
        raw = stored - f_env * v * h  # the step ahead predicted, assumed as long as the last
        alpha = 0.0
        if p.mode != OFF and raw < 0.0 and v != 0.0 and abs(v) > p.v_min:
            alpha = -raw / (h * v * v)
            if p.alpha_max > 0.0:
                alpha = min(alpha, p.alpha_max)
        force = f_env - alpha * v
        return (force, stored - force * v * h, alpha), (stored, force)

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self.commit(t, dt, u, self.evaluate(t, u)[1])

    def commit(self, t: float, dt: float, u: Sequence[float],
               memo: tuple[float, float]) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state."""
        self._stored, self._f_last = memo
        self._x_last = u[0]
        self._h = dt
        self._velocity.commit(u[0], u[1], dt)
