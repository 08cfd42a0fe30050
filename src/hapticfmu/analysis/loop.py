"""The parameters of the paper's 1-DOF loop, read from a flat ``role.parameter`` mapping."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace


def _number(value: object) -> float:
    if isinstance(value, str):
        lowered = value.strip().lower()
        if lowered in ("true", "false"):
            return float(lowered == "true")
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Hand:
    """The hand of hapticfmu.models.hand (its parameters there); ``drive`` 0: the input is
    the intended force F*, 1: the intended position x_d."""

    m_h: float = 0.3
    k_g: float = 2000.0
    b_g: float = 5.0
    k_a: float = 100.0
    b_a: float = 2.0
    drive: int = 0


@dataclass(frozen=True)
class Coupling:
    """The virtual coupling of hapticfmu.models.coupling: the wall then acts on its tool."""

    K_vc: float = 1000.0
    B_vc: float = 1.0
    m_e: float = 0.05
    velocity_from_position: bool = False


@dataclass(frozen=True)
class LoopParams:
    """SI units throughout; T is the sample period [s]."""

    m: float = 0.6576
    b: float = 1.566
    K: float = 200.0
    B: float = 1.0
    Bc: float = 0.0
    Kc: float = 0.0
    T: float = 1e-3
    dob: bool = False
    M_n: float = 0.6576
    B_n: float = 1.566
    cutoff: float = 30.0  # [Hz], each first-order section of Q
    order: int = 2
    wall_bd: bool = False  # velocity from the backward difference of position, per component
    controller_bd: bool = False
    dob_bd: bool = False
    wall_fc: float = 0.0  # [Hz] first-order low-pass on the velocity, per component; 0: none
    controller_fc: float = 0.0
    dob_fc: float = 0.0
    delay: int = 0  # computation delay: samples by which the DAC's output lags its command
    master: str = "gauss-seidel"
    hand: Hand | None = None  # a human hand holds the handle (None: an ideal force source)
    coupling: Coupling | None = None  # a virtual coupling between device and wall

    @classmethod
    def from_parameters(cls, values: Mapping[str, object], T: float,
                        master: str = "gauss-seidel") -> LoopParams:
        """The loop of a scenario, from its parameter values keyed by role.

        Parameters
        ----------
        values : mapping of str to number or text
            ``{"plant.m": 0.6576, "wall.K": 200.0, "controller.Bc": "3.0", ...}``: the keys
            name each component by its role (``orchestrator.core.roles``), not by its name in the
            scenario. The plant's ``m``, ``b`` and the wall's ``K``, ``B`` are required; a loop
            with no ``controller.*`` has no controller (Bc = Kc = 0), one with no ``dob.*``
            no DOB, one with ``hand.*`` a human hand on the handle.
        T : float
            Sample period [s].
        master : {"gauss-seidel", "jacobi"}
            The co-simulation master whose delays the analysis models.

        Raises
        ------
        KeyError
            A required parameter is missing (its key is the message).
        NotImplementedError
            What the linear analysis does not model: a unilateral wall, a DAC that quantizes
            or saturates or samples slower than T, Coulomb friction, a quantizing encoder.
        """
        g = {k: _number(v) for k, v in values.items() if not isinstance(v, bool)}
        g.update({k: float(v) for k, v in values.items() if isinstance(v, bool)})
        _check_modelled_parameters(g, T)
        base = cls()
        dob = "dob.enabled" in g

        def pick(key: str, default: float) -> float:
            return g.get(key, default)

        loop = replace(
            base, m=g["plant.m"], b=g["plant.b"], K=g["wall.K"], B=g["wall.B"],
            Bc=pick("controller.Bc", 0.0), Kc=pick("controller.Kc", 0.0), T=T,
            dob=dob and bool(g["dob.enabled"]), M_n=pick("dob.M_n", base.M_n),
            B_n=pick("dob.B_n", base.B_n), cutoff=pick("dob.cutoff", base.cutoff),
            order=int(pick("dob.order", base.order)),
            wall_bd=bool(pick("wall.velocity_from_position", 0.0)),
            controller_bd=bool(pick("controller.velocity_from_position", 0.0)),
            dob_bd=bool(pick("dob.velocity_from_position", 0.0)),
            wall_fc=pick("wall.velocity_cutoff", 0.0),
            controller_fc=pick("controller.velocity_cutoff", 0.0),
            dob_fc=pick("dob.velocity_cutoff", 0.0), delay=int(pick("zoh.delay", 0.0)),
            master=master, hand=_hand(g), coupling=_coupling(g),
        )
        refusal = _not_modelled(loop)
        if refusal:
            raise NotImplementedError(refusal)
        return loop


def _check_modelled_parameters(g: Mapping[str, float], T: float) -> None:
    """Raise KeyError for a missing required parameter, NotImplementedError for one the
    linear analysis does not model (see :meth:`LoopParams.from_parameters`)."""
    missing = [k for k in ("plant.m", "plant.b", "wall.K", "wall.B") if k not in g]
    if missing:
        raise KeyError(f"the loop analysis needs {', '.join(missing)}")
    if g.get("wall.unilateral", 0.0):
        raise NotImplementedError("the linear loop analysis does not model wall.unilateral")
    if g.get("zoh.bits", 0.0) or g.get("zoh.limit", 0.0) or g.get("zoh.Ts", 0.0) > T:
        raise NotImplementedError("the linear loop analysis models an ideal DAC at T")
    for key, what in (("plant.f_coulomb", "Coulomb friction"),
                      ("plant.resolution", "an encoder's quantization")):
        if g.get(key, 0.0):
            raise NotImplementedError(f"the linear loop analysis does not model {what} "
                                      f"({key} = {g[key]:g})")


def _not_modelled(p: LoopParams) -> str:
    """What the exact loop does not model in ``p`` (checked once, so every study refuses it
    in the same words), or ''."""
    if p.master == "jacobi":
        if p.dob or p.wall_bd or p.controller_bd or p.wall_fc or p.controller_fc or p.delay:
            return ("the Jacobi loop is modelled with the DOB off, the sampled, unfiltered "
                    "velocity and no DAC delay only")
        if p.hand is not None or p.coupling is not None:
            return "the Jacobi loop is modelled without a hand or a virtual coupling"
    if p.coupling is not None and p.wall_fc:
        return "the loop behind a virtual coupling is modelled with an unfiltered wall velocity"
    if p.hand is not None and p.hand.drive not in (0, 1):
        return f"hand.drive is 0 (force) or 1 (motion), not {p.hand.drive}"
    return ""


def _coupling(g: Mapping[str, float]) -> Coupling | None:
    if not any(k.startswith("coupling.") for k in g):
        return None
    base = Coupling()
    return Coupling(K_vc=g.get("coupling.K_vc", base.K_vc), B_vc=g.get("coupling.B_vc", base.B_vc),
                    m_e=g.get("coupling.m_e", base.m_e), velocity_from_position=bool(
                        g.get("coupling.velocity_from_position", 0.0)))


def _hand(g: Mapping[str, float]) -> Hand | None:
    if not any(k.startswith("hand.") for k in g):
        return None
    base = Hand()
    return Hand(**{name: type(getattr(base, name))(g.get(f"hand.{name}", getattr(base, name)))
                   for name in ("m_h", "k_g", "b_g", "k_a", "b_a", "drive")})
