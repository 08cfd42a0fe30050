"""Time-domain passivity on the 6-DOF device: the 1-DOF observer/controller
(:mod:`.passivity_control`) on each axis, or one energy budget on the 6-D port.

The pose coordinates' generalized forces are conjugate to q (:mod:`.stewart`), so the work of
a wrench held over a step is exactly sum_i F_i (q_i,k+1 - q_i,k): each axis's share is the
1-DOF observer's, and the 6-D port's energy is their sum.

``port = 0`` (the default), per axis: six independent observers and controllers, each
keeping its own E_i >= 0. Every E_i >= 0 implies sum_i E_i >= 0, so this also keeps the
6-port passive, and more: each axis of the display is passive whatever the others do. The
walls here are diagonal (``wall6``: one 1-port per axis), for which nothing is lost.

``port = 1``, the 6-D port: one budget E = sum_i E_i kept >= 0. It is the weaker condition
the coupled-stability argument needs (a passive 6-port display on a passive device and hand),
and the one a coupled environment (a wall whose normal is not an axis, a virtual object whose
spring couples translation and rotation) calls for: energy it moves between its axes is no
activity. But it lets one axis be active on energy another stored or the guide's damping
absorbed, until the budget is spent. The damping it adds is shaped by the nominal masses,
alpha_i = a M_n_i (a [1/s] the least keeping E >= 0): its dissipation is 2 a h times the
nominal kinetic energy, the units agree on every axis, and one bound a < 2/T keeps every axis
below the sampled loop's 2m/T edge. Axes in mode 0, or idle under their ``v_min``, take no
damping; each axis's ``alpha_max`` bounds its own, the deficit carried to the next steps.

Either way each axis's ``mode`` chooses its observer (2: energy bounding adds the axis's
``b_device`` share, the diagonal of the device's damping; the x-ry coupling of B_x is not
counted) and ``E_max`` caps that axis's stored energy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from ..signals import Signal, param
from .axes import six_axis
from .axis_names import AXES, HOME_DAMPING, HOME_MASS, axis_unit
from .passivity_control import OFF, PassivityControl

PER_AXIS, SIX_D_PORT = 0, 1

_PerAxis: Any = six_axis(
    PassivityControl, "PassivityControlSixAxes",
    "Passivity observer/controller or energy bounding on six axes, or on the 6-D port",
    {"b_device": HOME_DAMPING})

PassivityControl6Params = dataclasses.make_dataclass(
    "PassivityControl6Params",
    [("port", int, param(PER_AXIS, "1", "0 six observers, one per axis (E_* >= 0 each); 1 one "
                         "budget on the 6-D port (E_port >= 0)", min=0, max=1))]
    + [(f"M_n_{a}", float, param(HOME_MASS[a], axis_unit("kg", a),
                                 f"6-D port: the damping's shape, alpha = a M_n, axis {a}",
                                 min=1e-12)) for a in AXES],
    bases=(_PerAxis.Params,), frozen=True, namespace={"__module__": __name__})


class PassivityControl6(_PerAxis):
    """Inputs and outputs of ``PassivityControl`` on each axis, and ``E_port``, the 6-D
    port's observed energy (the sum of the axes' E)."""

    Params = PassivityControl6Params
    OUTPUTS = (*_PerAxis.OUTPUTS, Signal(
        "E_port", "output", "J", "Observed energy of the 6-D port: the axes' E summed",
        depends_on=tuple(f"{s}_{a}" for s in ("x", "v", "F_env") for a in AXES)))

    def __init__(self, params: Any) -> None:
        super().__init__(params)
        self._masses = tuple(getattr(params, f"M_n_{a}") for a in AXES)

    def retune(self, params: Any) -> None:
        super().retune(params)
        self._masses = tuple(getattr(params, f"M_n_{a}") for a in AXES)

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], tuple]:
        if self.p.port == SIX_D_PORT:
            return self._port(self._axes(u))
        y, r = super().evaluate(t, u)
        return (*y, y[6] + y[7] + y[8] + y[9] + y[10] + y[11]), r

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        if self.p.port == SIX_D_PORT:  # the axes' forces are the port's, not their own
            self.commit(t, dt, u, self._port(self._axes(u))[1])
        else:
            super().advance(t, dt, u)

    def _port(self, axes: Sequence[Sequence[float]]) -> tuple[tuple[float, ...], tuple]:
        seen = [c.observe(u) for c, u in zip(self.channels, axes)]
        h = seen[0][2]
        raw = 0.0
        for (stored, v, _), u in zip(seen, axes):
            raw += stored - u[2] * v * h
        alphas = self._damping(raw, h, seen)
        forces = [u[2] - alpha * v for u, alpha, (_, v, _) in zip(axes, alphas, seen)]
        energies = [stored - f * v * h for f, (stored, v, _) in zip(forces, seen)]
        total = 0.0
        for e in energies:
            total += e
        memos = tuple((None, (stored, f)) for f, (stored, _, _) in zip(forces, seen))
        return (*forces, *energies, *alphas, total), memos

    def _damping(self, raw: float, h: float, seen: Sequence[tuple[float, float, float]]
                 ) -> list[float]:
        """alpha_i = a M_n_i on the axes that take damping, a the least keeping E >= 0."""
        acting = [c.p.mode != OFF and v != 0.0 and abs(v) > c.p.v_min
                  for c, (_, v, _) in zip(self.channels, seen)]
        weight = 0.0
        for on, m, (_, v, _) in zip(acting, self._masses, seen):
            if on:
                weight += m * v * v
        if raw >= 0.0 or weight == 0.0 or h <= 0.0:
            return [0.0] * 6
        a = -raw / (h * weight)
        alphas = []
        for on, m, c in zip(acting, self._masses, self.channels):
            alpha = a * m if on else 0.0
            limit = c.p.alpha_max
            alphas.append(min(alpha, limit) if limit > 0.0 else alpha)
        return alphas
