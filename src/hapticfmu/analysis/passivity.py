"""Passivity of the sampled virtual wall (and controller damping) on the device.

For a handle moving as x = Re{X e^{j w t}}, sampled at t_k and a force F_k = -G(e^{jwT}) x_k held
over each step, the actuator's mean power is <F_a v> = |X|^2/(2T) Re{G (1 - e^{-jwT})}, and the
device's damper dissipates b w^2 |X|^2 / 2. The display is passive when the hand never gains
energy: b w^2/2 >= Re{G (1 - e^{-jwT})}/(2T) for every w up to Nyquist. G = (K + Kc) +
(B + Bc) D, with D = jw for the sampled velocity or (1 - e^{-jwT})/T for the backward
difference of position, each times the velocity filter (1 - a)/(1 - a e^{-jwT}) of a component
whose ``*_fc`` is set (wall and controller apart), times e^{-j d wT} for a DAC delay of d
samples. For the backward difference this is Colgate
& Schenkel's b > K T / 2 + |B| (with B + Bc: the controller's damping adds to the wall's).
"""

from __future__ import annotations

import math

import numpy as np

from .admittance import discrete_response, sampled_data_arrays
from .bisection import bracket, narrow
from .energy import (
    colgate_schenkel_factors,
    colgate_schenkel_required,
    energy_of_gain,
    nyquist_grid,
)
from .loop import LoopParams


def _up_to_nyquist(p: LoopParams, backward_difference: bool,
                   points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w over (0, pi/T], theta = w T and G(e^{jwT}) there."""
    w = nyquist_grid(p, points)
    return w, w * p.T, _force_gain(p, backward_difference, w)


def _force_gain(p: LoopParams, backward_difference: bool, w: np.ndarray,
                velocities: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """G(e^{jwT}): the sampled force per sampled position, F_k = -G x_k; ``velocities``
    (``_velocities``' at w, for p's T and filters) if the caller has them."""
    theta = w * p.T
    wall, controller = velocities or _velocities(p, backward_difference, w)
    gain = (p.K + p.Kc) + p.B * wall + p.Bc * controller
    return gain * np.exp(-1j * p.delay * theta)  # the DAC's computation delay


def _velocities(p: LoopParams, backward_difference: bool,
                w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The wall's and the controller's velocity per position at w, each filtered as its
    component has it: G's factors that do not depend on K, B or Bc."""
    theta = w * p.T
    back = np.exp(-1j * theta)  # e^{-jwT}, shared by the difference and the filters
    d = (1.0 - back) / p.T if backward_difference else 1j * w

    def filtered(cutoff_hz: float) -> np.ndarray:
        if cutoff_hz <= 0.0:
            return d
        a = math.exp(-2.0 * math.pi * cutoff_hz * p.T)
        return d * (1.0 - a) / (1.0 - a * back)

    return filtered(p.wall_fc), filtered(p.controller_fc)


def passivity_margin(p: LoopParams, backward_difference: bool, points: int = 20000) -> float:
    """The sinusoidal energy balance: what the energy test through the FMUs measures.

    Normalizing by w^2 makes the margin read as damping: at low frequency it is
    b - (K+Kc) T/2 + (B+Bc) for either velocity (the damping dissipates); the two differ near
    Nyquist, where the backward difference's damping term generates energy.

    Parameters
    ----------
    p : LoopParams
        The loop (the DOB is not modelled here).
    backward_difference : bool
        The wall and controller use the backward difference of position, else the sampled
        velocity.
    points : int
        Frequencies tried up to Nyquist.

    Returns
    -------
    float
        min over w of (dissipated - generated) power per |X|^2 / w^2 [N s/m]; >= 0: no
        sinusoid gains energy.
    """
    w, theta, g = _up_to_nyquist(p, backward_difference, points)
    generated = np.real(g * (1.0 - np.exp(-1j * theta))) / p.T
    return float(np.min(p.b - generated / w**2))


def colgate_schenkel(p: LoopParams) -> bool:
    """The classic condition b > K T / 2 + |B|, with the controller's Bc added to B.

    Parameters
    ----------
    p : LoopParams
        The loop.

    Returns
    -------
    bool
        Whether it holds.
    """
    return p.b > (p.K + p.Kc) * p.T / 2.0 + abs(p.B + p.Bc)


def colgate_schenkel_margin(p: LoopParams, backward_difference: bool,
                            points: int = 20000) -> float:
    """Colgate & Schenkel's necessary and sufficient condition for the sampled loop.

    Stricter than the sinusoidal energy balance (``passivity_margin``): it covers every motion,
    not only sinusoids. For the backward difference its minimum is b - K T/2 - |B + Bc|.

    Parameters
    ----------
    p : LoopParams
        The loop.
    backward_difference : bool
        The backward difference of position, else the sampled velocity.
    points : int
        Frequencies tried up to Nyquist.

    Returns
    -------
    float
        min over w of b - T/(2(1 - cos wT)) Re{(1 - e^{-jwT}) G(e^{jwT})} [N s/m]; >= 0:
        passive.
    """
    w, theta, g = _up_to_nyquist(p, backward_difference, points)
    return float(np.min(p.b - colgate_schenkel_required(p, theta, g)))


def energy_per_cycle(p: LoopParams, backward_difference: bool, omega: float,
                     amplitude: float, motion: str = "sine") -> float:
    """The energy the hand puts in per cycle of x = A sin(omega t), in steady state.

    The damper's dissipation minus the actuator's work.

    Parameters
    ----------
    p : LoopParams
        The loop.
    backward_difference : bool
        The backward difference of position, else the sampled velocity.
    omega : float
        Frequency of the motion [rad/s].
    amplitude : float
        Its amplitude A [m].
    motion : {"sine", "least-dissipating"}
        The sine itself (the damper takes pi b A^2 omega a cycle), or the motion through the
        same samples that dissipates least, straight between them (b A^2 (1 - cos wT)/T^2 on
        average): the actuator's work is the same for both, since it sees only the samples
        (exactly so with the backward difference), and the sign of this one is that of
        Colgate & Schenkel's condition at omega.

    Returns
    -------
    float
        Energy [J]; < 0: the display is active.
    """
    g = complex(_force_gain(p, backward_difference, np.array([omega]))[0])
    return energy_of_gain(p, g, omega, amplitude, motion)


def passivity_boundary(p: LoopParams, backward_difference: bool, K_high: float = 1e7) -> float:
    """The largest wall stiffness K for which Colgate & Schenkel's condition holds.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``K`` is ignored.
    backward_difference : bool
        The backward difference of position, else the sampled velocity.
    K_high : float
        Upper end of the search [N/m].

    Returns
    -------
    float
        K [N/m] where ``colgate_schenkel_margin`` (which falls as K rises) reaches 0, on its
        frequency grid; 0 when the loop is not passive even at K = 0. For the backward
        difference it is 2 (b - |B + Bc|) / T; for the sampled velocity 2 b / T, whatever the
        damping.
    """
    largest = _largest_passive(p, backward_difference, "K", K_high)
    return 0.0 if math.isnan(largest) else largest


def largest_passive_bc(p: LoopParams, backward_difference: bool,
                       Bc_high: float = 1e4) -> float:
    """The largest controller damping Bc >= 0 for which the loop is passive (Colgate &
    Schenkel).

    The margin is the least over frequency of functions affine in Bc, so it is concave in
    Bc and the passive Bc form one interval: its upper end is where the first of them
    reaches 0.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``Bc`` is ignored, its ``controller_fc`` filters the controller's
        velocity.
    backward_difference : bool
        The backward difference of position, else the sampled velocity.
    Bc_high : float
        Upper end of the search [N s/m].

    Returns
    -------
    float
        Bc [N s/m]; ``nan`` when the loop is not passive even at Bc = 0, ``inf`` when it is
        at ``Bc_high``.
    """
    return _largest_passive(p, backward_difference, "Bc", Bc_high)


def _largest_passive(p: LoopParams, backward_difference: bool, name: str, high: float,
                     points: int = 20000) -> float:
    """The upper end of the interval [0, x] of ``p.<name>`` (K or Bc) over which the loop is
    passive; nan if not passive at 0, inf if still passive at ``high``.

    G is affine in K and in Bc and the required damping is linear in G, so on the grid of
    ``colgate_schenkel_margin`` the margin is min_w (b - r0(w) - x r1(w)) and x is the least
    (b - r0)/r1 where r1 > 0: exact, where a bisection on the margin takes ~45 evaluations.
    """
    from dataclasses import replace

    def at(q: LoopParams, x: float) -> LoopParams:
        return replace(q, K=x) if name == "K" else replace(q, Bc=x)

    w = nyquist_grid(p, points)  # colgate_schenkel_margin's
    velocities = _velocities(p, backward_difference, w)  # G's and the required damping's
    scale, lag = colgate_schenkel_factors(p, w * p.T)  # factors, computed once for both
    at_zero = _force_gain(at(p, 0.0), backward_difference, w, velocities)
    slack = p.b - scale * np.real(lag * at_zero)  # colgate_schenkel_required's
    if np.min(slack) < 0.0:
        return math.nan
    per_unit = _force_gain(at(replace(p, K=0.0, Kc=0.0, B=0.0, Bc=0.0), 1.0),
                           backward_difference, w, velocities)
    slope = scale * np.real(lag * per_unit)
    rising = slope > 0.0
    if not rising.any():
        return math.inf
    largest = float(np.min(slack[rising] / slope[rising]))
    return math.inf if largest >= high else largest


# ---- the hand's port of the whole loop, the DOB on or off ------------------------------------
#
# With the DOB on the actuator's force depends on the measured hand force as well as on the
# motion, so the conditions above (a force law of the motion) do not cover it. What does: the
# hand's force is sampled and held over each step (as the co-simulation's operator and force
# sensor have it), so over step k the hand does exactly F_h[k] (x_{k+1} - x_k) of work. The
# loop is passive to the hand when that sum, from rest, is >= 0 for every force sequence:
# by Parseval, when the loop is stable and H(z) = (z - 1) X(z) / (T F(z)), the hand's force to
# the handle's mean velocity over the step, is positive real: Re H(e^{jwT}) >= 0 up to Nyquist.
# (Re Yt >= 0 of the sampled velocity v[k] is not the condition: v[k] is not the mean velocity
# over the step the force is held, and Re Yt < 0 near Nyquist even for the bare device.)


def hand_impedance(p: LoopParams, omega: np.ndarray) -> np.ndarray:
    """Z_h = 1/H(e^{jwT}), the impedance the hand's held force meets, the DOB as ``p`` has it.

    Parameters
    ----------
    p : LoopParams
        The loop (DOB, velocity estimates, filters, delay: the exact sampled-data loop).
    omega : array_like
        Frequencies [rad/s] in (0, pi/T].

    Returns
    -------
    ndarray of complex
        F_h / ((x_{k+1} - x_k)/T) [N s/m] at each frequency.
    """
    A, B, C = sampled_data_arrays(p)
    z = np.exp(1j * np.atleast_1d(np.asarray(omega, dtype=float)) * p.T)
    x = discrete_response(A, B[:, 0], C[0], z)
    return p.T / ((z - 1.0) * x)


def hand_port_margin(p: LoopParams, points: int = 20000) -> tuple[float, float]:
    """The least real part of the hand's impedance up to Nyquist, and where it is.

    Parameters
    ----------
    p : LoopParams
        The loop.
    points : int
        Frequencies tried up to Nyquist.

    Returns
    -------
    (float, float)
        min Re Z_h [N s/m] (>= 0: passive to the hand; ``-inf`` for a loop that is not stable,
        which is passive to no hand) and the frequency [rad/s] of the minimum. At low frequency
        Re Z_h is b + B + Bc - (K + Kc) T/2: the damping, less the held spring's lag.
    """
    if max(abs(np.linalg.eigvals(sampled_data_arrays(p)[0]))) >= 1.0:
        return -math.inf, math.nan
    w = nyquist_grid(p, points)
    real = np.real(hand_impedance(p, w))
    i = int(np.argmin(real))
    return float(real[i]), float(w[i])


def hand_energy_per_cycle(p: LoopParams, omega: float, amplitude: float) -> float:
    """The energy the hand puts in per cycle of the held force F_h[k] = A sin(omega k T), in
    steady state: sum over a period of F_h[k] (x_{k+1} - x_k) = (pi A^2 / omega) Re H.

    Parameters
    ----------
    p : LoopParams
        The loop.
    omega : float
        Frequency [rad/s], below Nyquist (at Nyquist the samples of a sine depend on its phase).
    amplitude : float
        A [N].

    Returns
    -------
    float
        Energy [J]; < 0: the loop gives the hand energy.
    """
    h = 1.0 / complex(hand_impedance(p, np.array([omega]))[0])
    return math.pi * amplitude**2 / omega * h.real


def largest_passive_bc_hand(p: LoopParams, Bc_high: float = 1e4) -> float:
    """The largest controller damping Bc >= 0 for which the loop is passive to the hand.

    Bc enters the closed loop, so the margin is not known to be concave in Bc: the passive
    Bc are scanned on 0 and 40 log-spaced values up to ``Bc_high``, and the first change from
    passive to not is bisected.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``Bc`` is ignored.
    Bc_high : float
        Upper end of the search [N s/m].

    Returns
    -------
    float
        Bc [N s/m]; ``nan`` when not passive at Bc = 0, ``inf`` when passive over the scan.
    """
    from dataclasses import replace

    def passive(bc: float) -> bool:
        return hand_port_margin(replace(p, Bc=bc), 4000)[0] >= 0.0

    if not passive(0.0):
        return math.nan
    found = bracket(passive, 0.0, np.geomspace(1e-2, Bc_high, 40))
    return math.inf if found is None else narrow(passive, *found, halvings=40)[0]
