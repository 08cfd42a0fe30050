"""The passivity bound of a sampled virtual wall on a device with Coulomb friction and a
quantizing position encoder (Abbott & Okamura, "Effects of position quantization and sampling
rate on virtual-wall passivity", IEEE Trans. Robotics 21(5), 2005)."""

from __future__ import annotations


def abbott_okamura_bound(b: float, T: float, f_coulomb: float, resolution: float) -> float:
    """The largest wall stiffness K [N/m] the bound allows: min(2 b / T, 2 f_c / Delta).

    2 b / T is Colgate & Schenkel's viscous condition (B = 0); 2 f_c / Delta asks Coulomb
    friction to hold the handle against the largest force error a count can make, K Delta / 2.
    Past it a constant push that sits between two counts is never held: the handle hunts
    between them (a limit cycle), which ``orchestrator.studies.quantization`` shows through
    the FMUs.

    Parameters
    ----------
    b : float
        Viscous friction [N s/m].
    T : float
        Sample period [s].
    f_coulomb : float
        Coulomb friction force [N].
    resolution : float
        Encoder resolution Delta [m]; 0 is an ideal sensor (no quantization bound).

    Returns
    -------
    float
        K [N/m].
    """
    viscous = 2.0 * b / T
    if resolution <= 0.0:
        return viscous
    return min(viscous, 2.0 * f_coulomb / resolution)


def hunting_push(K: float, resolution: float, counts: int = 10) -> float:
    """The push halfway between two counts of the wall's spring: the worst case for sticking.

    Parameters
    ----------
    K : float
        Wall stiffness [N/m].
    resolution : float
        Encoder resolution Delta [m] (ValueError if not > 0).
    counts : int
        The push sits between ``counts`` and ``counts + 1`` counts.

    Returns
    -------
    float
        K (counts + 1/2) Delta [N].
    """
    if resolution <= 0.0:
        raise ValueError(f"an encoder resolution > 0 is needed, got {resolution!r}")
    return K * (counts + 0.5) * resolution


__all__ = ["abbott_okamura_bound", "hunting_push"]
