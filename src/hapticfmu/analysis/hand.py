"""The loop with a human hand on the handle (hapticfmu.models.hand), exactly as co-simulated,
and the continuous-time picture beside it.

The hand closes the loop around the device: its force F_h_k = k_g (x_h - x_k) + b_g (v_h - v_k)
drives the exact sampled-data loop (``sampled_data_loop``), and its own state moves over each
step with the handle at x_k + v_k t and the intent held. The input is then the intent (F* or
x_d), and what the hand feels is v / F*: the device's Yt seen through the hand.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate
from scipy.linalg import expm

from .admittance import discrete_response, sampled_data_arrays
from .loop import Hand, LoopParams


def _hand_of(p: LoopParams) -> Hand:
    if p.hand is None:
        raise ValueError("the loop has no hand (LoopParams.hand is None)")
    return p.hand


def hand_step(hand: Hand, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The hand's exact step (the matrix exponential, as the FMU takes it).

    Parameters
    ----------
    hand : Hand
        The hand.
    T : float
        The step [s].

    Returns
    -------
    (ndarray, ndarray)
        Phi (3 x 3) over the state (x_h, v_h, x) and Gamma (3 x 3) over the held inputs
        (v, F*, x_d): the handle moves at its sampled velocity over the step.
    """
    h = hand
    a = np.array([[0.0, 1.0, 0.0],
                  [-(h.k_a + h.k_g) / h.m_h, -(h.b_a + h.b_g) / h.m_h, h.k_g / h.m_h],
                  [0.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0, 0.0], [h.b_g / h.m_h, 1.0 / h.m_h, h.k_a / h.m_h],
                  [1.0, 0.0, 0.0]])
    block = np.zeros((6, 6))
    block[:3, :3], block[:3, 3:] = a, b
    e = expm(block * T)
    return e[:3, :3], e[:3, 3:]


def hand_loop(p: LoopParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact sampled-data loop closed by the hand.

    Parameters
    ----------
    p : LoopParams
        The loop; ``p.hand`` the hand (ValueError if None).

    Returns
    -------
    (ndarray, ndarray, ndarray)
        A, B (the intent: F* or x_d by ``hand.drive``) and C (rows x, v, F_h) over the state
        (the device loop's, x_h, v_h).
    """
    A, B, C = sampled_data_arrays(p)
    return close_with_hand(A, B[:, 0], C, _hand_of(p), p.T)


def close_with_hand(Ad: np.ndarray, Bd: np.ndarray, Cd: np.ndarray, hand: Hand,
                    T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``hand_loop`` from the device loop (``sampled_data_loop``'s A, B[:, 0], C), which
    does not depend on the hand: a study over many hands builds it once.

    Parameters
    ----------
    Ad, Bd, Cd : ndarray
        The device loop: state matrix, the input F_h, rows x and v.
    hand : Hand
        The hand.
    T : float
        The step [s].

    Returns
    -------
    (ndarray, ndarray, ndarray)
        As ``hand_loop``.
    """
    n = Ad.shape[0]
    phi, gamma = hand_step(hand, T)
    x_row, v_row = Cd[0], Cd[1]
    force = np.zeros(n + 2)  # F_h_k over the state (device, x_h, v_h)
    force[:n] = -hand.k_g * x_row - hand.b_g * v_row
    force[n], force[n + 1] = hand.k_g, hand.b_g
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = Ad
    A[:n] += np.outer(Bd, force)
    for i in (0, 1):
        A[n + i, :n] = phi[i, 2] * x_row + gamma[i, 0] * v_row
        A[n + i, n:] = phi[i, :2]
    B = np.zeros(n + 2)
    B[n:] = gamma[:2, 1 + hand.drive]  # F* (drive 0) or x_d (drive 1)
    C = np.zeros((3, n + 2))
    C[0, :n], C[1, :n], C[2] = x_row, v_row, force
    return A, B, C


def hand_admittance(p: LoopParams, omega: np.ndarray, output: int = 1) -> np.ndarray:
    """The loop's response to the hand's intent at e^{j omega T}, as co-simulated.

    Parameters
    ----------
    p : LoopParams
        The loop with its hand.
    omega : array_like
        Frequencies [rad/s], up to pi/T.
    output : {0, 1, 2}
        x, v (what the hand feels: v / F*) or F_h.

    Returns
    -------
    ndarray of complex
        The output per unit of intent (per N of F*, or per m of x_d for a motion drive).
    """
    A, B, C = hand_loop(p)
    z = np.exp(1j * np.atleast_1d(np.asarray(omega, dtype=float)) * p.T)
    return discrete_response(A, B, C[output], z)


def hand_spectral_radius(p: LoopParams) -> float:
    """The largest pole magnitude of the loop with the hand.

    Parameters
    ----------
    p : LoopParams
        The loop with its hand.

    Returns
    -------
    float
        < 1: stable.
    """
    return float(max(abs(np.linalg.eigvals(hand_loop(p)[0]))))


def continuous_hand_admittance(p: LoopParams, omega: np.ndarray,
                               device: np.ndarray) -> np.ndarray:
    """v / F* for a hand holding a device of admittance ``device`` (v / F_h) at omega.

    With Z_g = b_g + k_g/s, Z_a = b_a + k_a/s and D = m_h s + Z_a + Z_g, the hand pushes
    F_h = (Z_g / D) F* - Z_h v with Z_h = Z_g (m_h s + Z_a) / D, so v / F* =
    Y (Z_g / D) / (1 + Y Z_h).

    Parameters
    ----------
    p : LoopParams
        The loop with its hand.
    omega : array_like
        Frequencies [rad/s].
    device : ndarray of complex
        The device's admittance v / F_h at ``omega``: the continuous Yt for the paper's
        picture, or Yv for the wall the hand should feel.

    Returns
    -------
    ndarray of complex
        v / F* [m/(N s)].
    """
    hand = _hand_of(p)
    s = 1j * np.asarray(omega, dtype=float)
    z_g = hand.b_g + hand.k_g / s
    z_a = hand.b_a + hand.k_a / s
    d = hand.m_h * s + z_a + z_g
    z_h = z_g * (hand.m_h * s + z_a) / d
    return device * (z_g / d) / (1.0 + device * z_h)


def hand_index(p: LoopParams, weight_hz: float = 60.0, reading: str = "wall",
               points: int = 20001) -> float:
    """Eq. 12 as the hand feels it: (1/pi) int_0^{pi/T} |w1 (Y_v,hand - Y_t,hand)|^2 d omega.

    Y_t,hand is v / F* of the exact loop with the hand (``hand_admittance``), Y_v,hand the same
    hand holding the ideal wall Yv (``continuous_hand_admittance`` with Yv). The hand's own
    dynamics weigh the error: what it cannot feel counts less.

    Parameters
    ----------
    p : LoopParams
        The loop with its hand.
    weight_hz : float
        Corner of the first-order weight w1 [Hz].
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).
    points : int
        Frequencies of the trapezoid rule over (0, pi/T].

    Returns
    -------
    float
        J [m^2/(N^2 s^3)].
    """
    from .admittance import virtual_admittance
    from .transparency import low_pass_weight

    w = np.linspace(1e-3, np.pi / p.T, points)
    ideal = continuous_hand_admittance(p, w, virtual_admittance(p, w, reading))
    if _hand_of(p).drive == 1:  # per x_d: the arm pushes with k_a x_d where F* would
        ideal = ideal * _hand_of(p).k_a
    err = ideal - hand_admittance(p, w)
    return float(integrate.trapezoid(np.abs(low_pass_weight(w, weight_hz) * err) ** 2, w)
                 / np.pi)


def hand_port_energy(p: LoopParams, omega: float, amplitude: float) -> float:
    """The energy [J] the hand delivers to the handle per cycle of a sine intent (F* or x_d of
    ``amplitude`` at ``omega``), in steady state: its force is held over each step, so each
    step delivers F_h_k (x_{k+1} - x_k) exactly.

    Parameters
    ----------
    p : LoopParams
        The loop with its hand.
    omega : float
        Frequency of the intent [rad/s].
    amplitude : float
        Its amplitude [N, or m for a motion drive].

    Returns
    -------
    float
        Energy [J] per cycle; > 0: the hand works on the display.
    """
    A, B, C = hand_loop(p)
    z = np.exp(1j * np.array([omega * p.T]))
    x = discrete_response(A, B, C[0], z)[0] * amplitude
    force = discrete_response(A, B, C[2], z)[0] * amplitude
    per_step = 0.5 * float(np.real(force * np.conj(x * (z[0] - 1.0))))
    return per_step * 2.0 * np.pi / (omega * p.T)
