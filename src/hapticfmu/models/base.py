"""What every component model is, the velocity estimate several of them share, and the
velocity-feedback lifecycle of the wall and the controller.

Lifecycle of a component::

    c = Model(Model.Params(...))   # parameters are fixed for the life of the object
    c.reset(t0)                    # state to its initial value at the start time
    loop over samples k:
        y = c.outputs(t_k, u_k)    # pure: may be called any number of times
        c.advance(t_k, dt, u_k)    # commit the sample at t_k, move the state to t_k + dt

Inputs and outputs are plain tuples of floats ordered as ``INPUTS`` and ``OUTPUTS``. An output
whose ``depends_on`` is empty is a function of the state only (the plant's position); the others
are *direct feedthrough*: computed from the inputs at the same instant, as a sampled-data
controller computes the force for [t_k, t_k+1) from the position sampled at t_k.

Every model declares its state in ``STATE``: the attributes ``reset`` sets and ``outputs`` or
``advance`` read (see :mod:`.state`, which saves and restores them).

A model may also offer ``evaluate(t, u) -> (outputs, memo)`` and ``commit(t, dt, u, memo)``,
which is ``advance`` given the memo of an ``evaluate`` at the same inputs and state: a host that
has computed the outputs need not compute them again to advance (:mod:`.axes` does so).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar, Generic, Protocol, TypeVar

from ..signals import Signal, param

# Inputs and the option shared by every sampled-data component that acts on the handle's motion.
SAMPLED_POSITION = Signal("x", "input", "m", "Sampled handle position")
SAMPLED_VELOCITY = Signal("v", "input", "m/s", "Sampled handle velocity")


def velocity_option() -> bool:
    """The ``velocity_from_position`` parameter field (see :class:`VelocityEstimate`)."""
    return param(False, "1", "Use the backward difference of x instead of the measured velocity")


def velocity_cutoff_option() -> float:
    """The ``velocity_cutoff`` parameter field (see :class:`VelocityEstimate`)."""
    return param(0.0, "Hz", "First-order low-pass on the velocity used; 0 is no filter", min=0.0)


class Component(Protocol):
    Params: ClassVar[type]
    STATE: ClassVar[tuple[str, ...]]  # what reset sets and advance reads (see .state)
    INPUTS: ClassVar[tuple[Signal, ...]]
    OUTPUTS: ClassVar[tuple[Signal, ...]]
    DESCRIPTION: ClassVar[str]

    def reset(self, t0: float) -> None: ...

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]: ...

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None: ...


class VelocityEstimate:
    """The velocity a sampled-data controller uses at t_k.

    Either the measured velocity input as it is, or the backward difference of position
    (x_k - x_{k-1}) / (t_k - t_{k-1}), which is what encoder-based devices compute; the
    difference is 0 at the first sample, where there is no previous position.

    With ``cutoff_hz`` > 0 that velocity v_k is low-passed by the first-order IIR
    v^_k = a v^_{k-1} + (1 - a) v_k, a = exp(-2 pi cutoff_hz (t_k - t_{k-1})): the pole-matched
    1/(s/(2 pi f_c) + 1). At the first sample the filter starts at its input, v^_0 = v_0.
    """

    STATE = ("_x_prev", "_dt_prev", "_filtered_prev")  # see hapticfmu.models.state

    def __init__(self, from_position: bool, cutoff_hz: float = 0.0) -> None:
        self.from_position = from_position
        self.cutoff_hz = cutoff_hz
        self.reset()

    def reset(self) -> None:
        self._x_prev = 0.0
        self._dt_prev = 0.0
        self._filtered_prev = 0.0

    def value(self, x: float, v_measured: float) -> float:
        if self.from_position:
            raw = 0.0 if self._dt_prev <= 0.0 else (x - self._x_prev) / self._dt_prev
        else:
            raw = v_measured
        if self.cutoff_hz <= 0.0 or self._dt_prev <= 0.0:
            return raw
        a = math.exp(-2.0 * math.pi * self.cutoff_hz * self._dt_prev)
        return a * self._filtered_prev + (1.0 - a) * raw

    def commit(self, x: float, v_measured: float, dt: float,
               value: float | None = None) -> None:
        """Close the sample at t_k (position x, measured velocity v); the next is dt later.

        ``value``, when given, is ``value(x, v_measured)`` since the last commit, not
        computed again.
        """
        self._filtered_prev = self.value(x, v_measured) if value is None else value
        self._x_prev = x
        self._dt_prev = dt


class VelocityOptions(Protocol):
    """The parameters a :class:`VelocityFeedback` model reads for its velocity estimate."""

    @property
    def velocity_from_position(self) -> bool: ...

    @property
    def velocity_cutoff(self) -> float: ...


P = TypeVar("P", bound=VelocityOptions)


class VelocityFeedback(Generic[P]):
    """A sampled-data law on the handle's position x and velocity estimate v (the wall, the
    transparency controller): the lifecycle of :mod:`.base` around one :class:`VelocityEstimate`,
    whose state is the model's. A subclass gives ``Params``, its signals and :meth:`law`."""

    STATE = ("_velocity",)

    def __init__(self, params: P) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position, params.velocity_cutoff)

    def law(self, x: float, v: float, u: Sequence[float]) -> tuple[float, ...]:
        """The outputs from the position x [m], the velocity estimate v [m/s] and the inputs."""
        raise NotImplementedError

    def reset(self, t0: float) -> None:
        self._velocity.reset()

    def retune(self, params: P) -> None:
        """New gains from the next output on; the velocity estimate's state is kept."""
        self.p = params

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], float]:
        """The outputs, and the velocity estimate ``commit`` takes."""
        x = u[0]
        v = self._velocity.value(x, u[1])
        return self.law(x, v, u), v

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self._velocity.commit(u[0], u[1], dt)

    def commit(self, t: float, dt: float, u: Sequence[float], memo: float) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state."""
        self._velocity.commit(u[0], u[1], dt, memo)
