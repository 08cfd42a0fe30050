"""Six-axis versions of the 1-DOF components: one component, six independent channels.

The paper's per-axis scheme (Eq. 5: with a DOB on every axis the device is six 1-DOF systems)
maps onto one FMU per component with six channels, not six FMUs per component: the system keeps
its six components and its wiring reads like the 1-DOF loop (``"plant.x_*" = ["wall.x_*"]``),
and the master makes one get/set/doStep per component per step instead of six.

Every variable of the 1-DOF model ``name`` becomes ``name_x .. name_rz`` (the axis suffixes of
:data:`~hapticfmu.models.axis_names.AXES`), with rotational units on rx, ry, rz. Each
parameter gets per-axis defaults, so a scenario sets ``dob.M_n_rx`` like any other.
"""

from __future__ import annotations

import dataclasses
from array import array
from collections.abc import Mapping, Sequence
from itertools import chain
from typing import Any

from ..signals import Signal, param
from .axis_names import AXES, HOME_DAMPING, HOME_MASS, axis_unit
from .controller import Controller
from .dob import DisturbanceObserver
from .operator import Operator
from .virtual_wall import VirtualWall
from .zoh_dac import ZohDac

_ROTATIONAL = {"rx", "ry", "rz"}


def _params_type(model: Any, name: str,
                 defaults: Mapping[str, Mapping[str, Any]]) -> type:
    fields = []
    for f in dataclasses.fields(model.Params):
        meta = f.metadata
        for a in AXES:
            default = defaults.get(f.name, {}).get(a, f.default)
            fields.append((f"{f.name}_{a}", f.type, param(
                default, axis_unit(meta["unit"], a), f"{meta['description']}, axis {a}",
                min=meta["min"],
                max=meta["max"], tunable=meta.get("tunable", False))))
    return dataclasses.make_dataclass(f"{name}Params", fields, frozen=True,
                                      namespace={"__module__": __name__})


def _signals(rows: Sequence[Signal]) -> tuple[Signal, ...]:
    # Grouped by signal, then axis: the inputs of axis k are u[k::6].
    return tuple(dataclasses.replace(
        row, name=f"{row.name}_{a}", unit=axis_unit(row.unit, a),
        description=f"{row.description}, axis {a}",
        depends_on=tuple(f"{d}_{a}" for d in row.depends_on)) for row in rows for a in AXES)


# Unrolled over the six axes: in CPython 3.11 a comprehension or zip per call costs more than
# the channels' own arithmetic. Each result r is (outputs, memo), as ``evaluate`` returns.
def _one_output(r: Sequence[Any]) -> tuple[float, ...]:
    ((a,), _), ((b,), _), ((c,), _), ((d,), _), ((e,), _), ((f,), _) = r
    return (a, b, c, d, e, f)


def _two_outputs(r: Sequence[Any]) -> tuple[float, ...]:
    ((a, g), _), ((b, h), _), ((c, i), _), ((d, j), _), ((e, k), _), ((f, m), _) = r
    return (a, b, c, d, e, f, g, h, i, j, k, m)


def _any_outputs(r: Sequence[Any]) -> tuple[float, ...]:
    return tuple(chain.from_iterable(zip(*(y for y, _ in r))))  # signal-major, as OUTPUTS


_INTERLEAVE = {1: _one_output, 2: _two_outputs}


class _SixAxis:
    """Six channels of one 1-DOF model, one per axis (a class of :func:`six_axis` gives
    ``MODEL`` and the signals)."""

    MODEL: Any
    Params: type
    DESCRIPTION: str
    INPUTS: tuple[Signal, ...]
    OUTPUTS: tuple[Signal, ...]
    STATE = ("channels",)  # each channel declares its own

    def __init__(self, params: Any) -> None:
        model = self.MODEL
        self.p = params
        self.channels = [model(self._axis_params(params, a)) for a in AXES]
        self._interleave = _INTERLEAVE.get(len(model.OUTPUTS), _any_outputs)
        self._has_inputs = bool(model.INPUTS)
        self._evaluate = tuple(c.evaluate for c in self.channels)
        self._commit = tuple(c.commit for c in self.channels)
        self._advance = tuple(c.advance for c in self.channels)
        self._bound: object = None
        self._views: tuple = ()

    @classmethod
    def _axis_params(cls, params: Any, a: str) -> Any:
        fields = dataclasses.fields(cls.MODEL.Params)
        return cls.MODEL.Params(**{f.name: getattr(params, f"{f.name}_{a}") for f in fields})

    def bind_inputs(self, u: array) -> None:
        """Take ``u``, which the caller passes on every call and never resizes, through
        a strided view per axis instead of a copy per call."""
        view = memoryview(u)
        self._bound = u
        self._views = tuple(view[k::6] for k in range(6))

    def _axes(self, u: Sequence[float]) -> tuple:
        if u is self._bound:
            return self._views
        if not self._has_inputs:  # nothing to split; Operator ignores its (empty) inputs
            return (u, u, u, u, u, u)
        return (u[0::6], u[1::6], u[2::6], u[3::6], u[4::6], u[5::6])

    def reset(self, t0: float) -> None:
        for c in self.channels:
            c.reset(t0)

    def retune(self, params: Any) -> None:
        self.p = params
        for a, c in zip(AXES, self.channels):
            c.retune(self._axis_params(params, a))

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], tuple]:
        """The outputs, and the axes' memos ``commit`` takes (see :mod:`.base`)."""
        u0, u1, u2, u3, u4, u5 = self._axes(u)
        e0, e1, e2, e3, e4, e5 = self._evaluate
        r = (e0(t, u0), e1(t, u1), e2(t, u2), e3(t, u3), e4(t, u4), e5(t, u5))
        return self._interleave(r), r

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        u0, u1, u2, u3, u4, u5 = self._axes(u)
        a0, a1, a2, a3, a4, a5 = self._advance
        a0(t, dt, u0)
        a1(t, dt, u1)
        a2(t, dt, u2)
        a3(t, dt, u3)
        a4(t, dt, u4)
        a5(t, dt, u5)

    def commit(self, t: float, dt: float, u: Sequence[float], r: tuple) -> None:
        """``advance``, with the memos of ``evaluate`` at these inputs and this state."""
        u0, u1, u2, u3, u4, u5 = self._axes(u)
        c0, c1, c2, c3, c4, c5 = self._commit
        c0(t, dt, u0, r[0][1])
        c1(t, dt, u1, r[1][1])
        c2(t, dt, u2, r[2][1])
        c3(t, dt, u3, r[3][1])
        c4(t, dt, u4, r[4][1])
        c5(t, dt, u5, r[5][1])


def six_axis(model: Any, name: str, description: str,
             defaults: Mapping[str, Mapping[str, Any]] | None = None) -> type:
    """A component class running six instances of ``model``, one per axis.

    Parameters
    ----------
    model : type
        A 1-DOF component with ``evaluate`` and ``commit`` besides ``outputs`` and
        ``advance`` (see :mod:`hapticfmu.models.base`).
    name, description : str
        The class's name and ``DESCRIPTION``.
    defaults : mapping, optional
        Per-axis parameter defaults, ``{field: {axis: value}}``; else the model's.

    Returns
    -------
    type
        The component: its inputs of axis k are ``u[k::6]``, its outputs signal-major.
    """
    return type(name, (_SixAxis,), {
        "MODEL": model, "Params": _params_type(model, name, defaults or {}),
        "DESCRIPTION": description, "INPUTS": _signals(model.INPUTS),
        "OUTPUTS": _signals(model.OUTPUTS), "__module__": __name__, "__qualname__": name})


def _per_axis(x: object, others: object, rotational: object | None = None) -> dict[str, object]:
    return {a: x if a == "x" else (rotational if a in _ROTATIONAL and rotational is not None
                                   else others) for a in AXES}


Operator6 = six_axis(Operator, "Operator6", "Human operator wrench on the handle, six axes",
                     {"amplitude": _per_axis(2.0, 0.0)})
ZohDac6 = six_axis(ZohDac, "ZohDac6", "ZOH/DAC of the six actuator wrench channels")
# The paper's wall on x; on the other axes a stiff virtual guide that holds the handle on the
# line of the wall, which is what a 1-D virtual environment is for a 6-DOF device.
VirtualWall6 = six_axis(VirtualWall, "VirtualWall6",
                        "Virtual wall on x, stiff guide on the other five axes",
                        {"K": _per_axis(200.0, 2000.0, 20.0), "B": _per_axis(1.0, 20.0, 0.2)})
Controller6 = six_axis(Controller, "Controller6", "Transparency controller C(s) on each axis")
# Q: the paper gives none. Decoupling needs |1 - Q| small at the x resonance (2.8 Hz); a
# binomial Q of order n has |1 - Q| ~ n w tau there, so first order at 60 Hz (-24 dB below
# the cut-off) rather than the 1-DOF default of second order at 30 Hz (-15 dB).
DisturbanceObserver6 = six_axis(
    DisturbanceObserver, "DisturbanceObserver6",
    "Per-axis disturbance observer (Eq. 5), nominal values of the default device",
    {"M_n": HOME_MASS, "B_n": HOME_DAMPING, "order": dict.fromkeys(AXES, 1),
     "cutoff": dict.fromkeys(AXES, 60.0)})
