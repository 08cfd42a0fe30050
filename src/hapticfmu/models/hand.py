"""The human hand holding the handle: a mass on a grasp spring-damper, moved by the arm.

Not an ideal force source: the hand's mass m_h holds the handle through the grasp (skin and
fingers: k_g, b_g) and is pulled by the arm's muscles, an intended force F* and a spring k_a
towards an intended position x_d, against the arm's damping b_a (the equilibrium-point picture
of arm control)::

    m_h dv_h/dt = F* + k_a (x_d - x_h) - b_a v_h - F_h
    F_h = k_g (x_h - x) + b_g (v_h - v)        (the force on the handle, +x)

The defaults are representative magnitudes for a hand gripping a desktop handle, not one
subject's identification: grasp stiffness and damping rise with grip force (Hasser &
Cutkosky, "System identification of the human hand grasping a haptic knob", HAPTICS 2002),
and the form is the second-order hand with a compliant grasp used by Speich, Shao & Goldfarb
("Modeling the human hand as it interacts with a telemanipulation system", Mechatronics 15,
2005). Set them to the hand you model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .linear import zoh
from .operator import Operator, OperatorParams

DRIVES = {0: "force", 1: "motion"}


@dataclass(frozen=True)
class HandParams(OperatorParams):
    drive: int = param(0, "1", "What the waveform is: 0 the intended force F* [N], 1 the "
                       "intended position x_d [m]", min=0, max=1)
    m_h: float = param(0.3, "kg", "Mass of the hand", min=1e-6)
    k_g: float = param(2000.0, "N/m", "Grasp stiffness between hand and handle", min=0.0)
    b_g: float = param(5.0, "N.s/m", "Grasp damping between hand and handle", min=0.0)
    k_a: float = param(100.0, "N/m", "Arm stiffness towards the intended position", min=0.0)
    b_a: float = param(2.0, "N.s/m", "Arm damping", min=0.0)


class Hand:
    """The hand's state is integrated exactly over each step for the handle moving at its
    sampled velocity from its sampled position (x_k + v_k t), with F* and x_d held. It takes
    hold at rest where the handle first is (x_h = x, grasp and arm relaxed); x_d is measured
    from there."""

    Params = HandParams
    DESCRIPTION = "Human hand holding the handle: mass, grasp spring-damper, arm impedance"
    INPUTS = (
        Signal("x", "input", "m", "Handle position"),
        Signal("v", "input", "m/s", "Handle velocity"),
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Force the hand applies to the handle, +x positive",
               depends_on=("x", "v")),
        Signal("x_h", "output", "m", "Position of the hand"),
        Signal("v_h", "output", "m/s", "Velocity of the hand"),
        Signal("intent", "output", "1", "The intended force F* [N] or position x_d [m]"),
    )

    # _phi, _gamma: the exact step for the step size _h
    STATE = ("_intent", "_placed", "_x_rest", "x_h", "v_h", "_h", "_phi", "_gamma")

    def __init__(self, params: HandParams) -> None:
        self.p = params
        self._intent = Operator(params)
        self._h = -1.0
        self._phi: list[list[float]] = []
        self._gamma: list[list[float]] = []
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self._placed = False  # the hand takes hold where the handle is, its grasp relaxed
        self._x_rest = 0.0
        self.x_h = 0.0
        self.v_h = 0.0

    def _hand_position(self, x: float) -> float:
        return self.x_h if self._placed else x

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        p = self.p
        x_h = self._hand_position(u[0])
        force = p.k_g * (x_h - u[0]) + p.b_g * (self.v_h - u[1])
        return (force, x_h, self.v_h, self._intent.force(t))

    def _discretize(self, h: float) -> None:
        p = self.p
        # state (x_h, v_h, x); held inputs (v, F*, x_d); the handle's x moves at v
        a = [[0.0, 1.0, 0.0],
             [-(p.k_a + p.k_g) / p.m_h, -(p.b_a + p.b_g) / p.m_h, p.k_g / p.m_h],
             [0.0, 0.0, 0.0]]
        b = [[0.0, 0.0, 0.0], [p.b_g / p.m_h, 1.0 / p.m_h, p.k_a / p.m_h], [1.0, 0.0, 0.0]]
        self._phi, self._gamma = zoh(a, b, h)
        self._h = h

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        if dt != self._h:
            self._discretize(dt)
        if not self._placed:
            self._x_rest = u[0]  # where the arm holds the hand with no intent
        intent = self._intent.force(t)
        held = ((u[1], intent, self._x_rest) if self.p.drive == 0
                else (u[1], 0.0, self._x_rest + intent))
        state = (self._hand_position(u[0]), self.v_h, u[0])
        self._placed = True
        new = [sum(f * s for f, s in zip(self._phi[i], state))
               + sum(g * w for g, w in zip(self._gamma[i], held)) for i in (0, 1)]
        self.x_h, self.v_h = new
