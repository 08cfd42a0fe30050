"""The transparency index J of Eq. 11/12: how far the transmitted admittance is from Yv."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import integrate

from .admittance import (
    continuous_admittance,
    sampled_data_admittance,
    virtual_admittance,
    virtual_coefficients,
)
from .loop import LoopParams
from .weight import Weight

# python-control (~1.5 s to import) only where a discrete model is simulated: the frequency
# readings, which a sweep point and the stability map compute, need numpy only
if TYPE_CHECKING:
    import control


def _yv_grows(p: LoopParams, reading: str) -> bool:
    """Yv grows like s without bound (B = 0; Bc = 0 as printed): its weighted error does not
    decay with frequency, and J is infinite under every form of Eq. 11/12."""
    return virtual_coefficients(p, reading)[0] == 0.0


def _squared_error(p: LoopParams, model: control.TransferFunction, force: np.ndarray,
                   measured: np.ndarray) -> float:
    """int (y - measured)^2 dt, y the discrete ``model``'s response to the sampled force."""
    y = _response(model, force)
    return float(p.T * np.sum((y - np.asarray(measured)) ** 2))


def _response(model: control.TransferFunction, force: np.ndarray) -> np.ndarray:
    """The discrete SISO ``model``'s response from rest to ``force``, one sample a step: a
    direct-form filter on its coefficients, what control.forced_response gives to ~1e-14 in
    a thousandth of the time (its dlsim steps the state from Python)."""
    from scipy.signal import lfilter

    num, den = (np.asarray(c[0][0], dtype=float) for c in (model.num, model.den))
    num = np.concatenate([np.zeros(len(den) - len(num)), num])  # powers of z^-1
    return np.asarray(lfilter(num, den, np.asarray(force, dtype=float)))


def low_pass_weight(omega: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """w1(j omega) = wc/(j omega + wc), the default weight of the index J.

    The paper's "low pass filter ranging from 40 to 80 Hz", read as a first-order low-pass.

    Parameters
    ----------
    omega : array_like
        Frequencies [rad/s].
    cutoff_hz : float
        Corner frequency [Hz].

    Returns
    -------
    ndarray of complex
    """
    return Weight("lowpass", 0.0, cutoff_hz).response(omega)


def _weight_of(weight: Weight | None, weight_hz: float | None) -> Weight:
    if weight is not None and weight_hz is not None:
        raise TypeError("give weight or weight_hz, not both")
    return weight if weight is not None else Weight("lowpass", 0.0, weight_hz or 60.0)


def index_frequency_domain(p: LoopParams, *, reading: str = "wall",
                           weight_hz: float | None = None, model: str = "continuous",
                           weight: Weight | None = None) -> float:
    """Eq. 12: J = (1/2 pi) int |w1 (Yv - Yt)|^2 d omega over all frequencies.

    Parameters
    ----------
    p : LoopParams
        The loop.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).
    weight_hz : float, optional
        Corner of a first-order low-pass w1 [Hz] (the paper: 40-80 Hz); default 60.
    model : {"continuous", "sampled"}
        Yt from Eq. 10, or the exact sampled-data Yt, whose integral runs over the Nyquist band
        (-pi/T, pi/T) as Parseval's theorem for sequences has it.
    weight : Weight, optional
        w1 itself, instead of ``weight_hz`` (e.g. the band ``Weight.parse("band:12-25")``).

    Returns
    -------
    float
        J [m^2/(N^2 s^3)]; ``inf`` where Yv's error does not decay with frequency (B = 0, or
        Bc = 0 in the paper's reading) and w1 does not end.

    Raises
    ------
    ValueError
        An unknown model, or a band above the Nyquist frequency of the sampled model.
    TypeError
        Both ``weight`` and ``weight_hz``.
    """
    w1 = _weight_of(weight, weight_hz)
    if w1.kind == "lowpass" and _yv_grows(p, reading):
        return math.inf
    if model not in ("continuous", "sampled"):
        raise ValueError(f"unknown model '{model}' (continuous or sampled)")
    if w1.kind == "band":
        return _band_index(p, reading, w1, model)
    if model == "continuous":
        def integrand(w: float) -> float:
            w_ = np.array([max(w, 1e-9)])
            err = virtual_admittance(p, w_, reading) - continuous_admittance(p, w_)
            return float(abs(w1.response(w_)[0] * err[0]) ** 2)
        wn = math.sqrt((p.K + p.Kc) / p.m)
        total = 0.0
        for lo, hi in ((0.0, 0.5 * wn), (0.5 * wn, 2 * wn), (2 * wn, 200 * wn)):
            total += integrate.quad(integrand, lo, hi, limit=400)[0]
        total += integrate.quad(integrand, 200 * wn, math.inf, limit=400)[0]
        return total / math.pi
    w = np.linspace(1e-6, math.pi / p.T, 40001)
    err = virtual_admittance(p, w, reading) - sampled_data_admittance(p, w)
    return float(integrate.trapezoid(np.abs(w1.response(w) * err) ** 2, w) / math.pi)


BAND_POINTS = 4001  # trapezoid points across a band weight's band (sampled-data Yt)


def _band_index(p: LoopParams, reading: str, w1: Weight, model: str) -> float:
    """(1/pi) int over the band of |Yv - Yt|^2 d omega (w1 = 1 there, 0 elsewhere)."""
    lo, hi = (2.0 * math.pi * f for f in (w1.low_hz, w1.high_hz))
    damping, stiffness = virtual_coefficients(p, reading)
    if damping == 0.0 and stiffness == 0.0:
        return math.inf  # Yv = s/0
    if model == "continuous":
        def integrand(w: float) -> float:
            w_ = np.array([max(w, 1e-9)])
            err = virtual_admittance(p, w_, reading) - continuous_admittance(p, w_)
            return float(abs(err[0]) ** 2)
        return integrate.quad(integrand, lo, hi, limit=400)[0] / math.pi
    w = _band_grid(p, w1)
    err = virtual_admittance(p, w, reading) - sampled_data_admittance(p, w)
    return float(integrate.trapezoid(np.abs(err) ** 2, w) / math.pi)


def band_index_measured(p: LoopParams, force: np.ndarray, v_h: np.ndarray, weight: Weight,
                        reading: str = "wall") -> float:
    """Eq. 12 with a band weight, from a recorded run: (1/pi) int_band |E/F|^2 d omega.

    E and F are the DTFTs of the error v_v - v_h (v_v: the discrete Yv's response to the same
    sampled force) and of the force: E/F is the error's transfer function Yv - Yt, measured,
    whatever the input (a run long enough to have settled; F without zeros in the band).

    Parameters
    ----------
    p : LoopParams
        The loop.
    force : array_like
        The operator force samples F_h[k] [N], each held over its step.
    v_h : array_like
        The handle velocity samples v[k] [m/s] of the same run.
    weight : Weight
        A band weight.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).

    Returns
    -------
    float
        J [m^2/(N^2 s^3)], on the scale of ``index_frequency_domain``; ``nan`` where Yv has no
        discrete form (it grows like s).
    """
    if virtual_coefficients(p, reading)[0] == 0.0:
        return math.nan
    force = np.asarray(force, dtype=float)
    t = np.arange(len(force)) * p.T
    v_v = _response(discrete_virtual_admittance(p, reading), force)
    w = _band_grid(p, weight)
    kernel = np.exp(-1j * np.outer(w, t))  # DTFT at each band frequency
    ratio = (kernel @ (v_v - np.asarray(v_h, dtype=float))) / (kernel @ force)
    return float(integrate.trapezoid(np.abs(ratio) ** 2, w) / math.pi)


def band_index_discrete(p: LoopParams, weight: Weight, reading: str = "wall") -> float:
    """``band_index_measured``'s exact value: (1/pi) int_band |Yv_d - Yt|^2 d omega, Yv_d the
    ZOH-discrete Yv and Yt the exact sampled-data admittance, on the same grid.

    Parameters
    ----------
    p : LoopParams
        The loop.
    weight : Weight
        A band weight.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).

    Returns
    -------
    float
        J [m^2/(N^2 s^3)]; ``nan`` where Yv has no discrete form.
    """
    if virtual_coefficients(p, reading)[0] == 0.0:
        return math.nan
    yv = discrete_virtual_admittance(p, reading)
    w = _band_grid(p, weight)
    z = np.exp(1j * w * p.T)
    num, den = (np.asarray(c, dtype=float).ravel() for c in (yv.num[0][0], yv.den[0][0]))
    err = np.polyval(num, z) / np.polyval(den, z) - sampled_data_admittance(p, w)
    return float(integrate.trapezoid(np.abs(err) ** 2, w) / math.pi)


def _band_grid(p: LoopParams, weight: Weight) -> np.ndarray:
    if weight.kind != "band":
        raise ValueError(f"weight {weight.spec}: a band weight is needed here")
    hi = 2.0 * math.pi * weight.high_hz
    if hi > math.pi / p.T:
        raise ValueError(f"weight {weight.spec}: the band ends above the Nyquist frequency "
                         f"{0.5 / p.T:g} Hz")
    return np.linspace(max(2.0 * math.pi * weight.low_hz, 1e-6), hi, BAND_POINTS)


def db_mismatch(p: LoopParams, band: tuple[float, float] = (1.0, 100.0), *,
                points: int = 2000, reading: str = "wall", spacing: str = "log") -> float:
    """The mean squared mismatch of |Yt| (exact sampled-data) and |Yv| in dB over a band.

    (1/ln(w_hi/w_lo)) int (20 log10 |Yt/Yv|)^2 d(ln omega): the average over log frequency,
    as a Bode plot shows the band, computed as the mean over ``points`` log-spaced frequencies
    (ends included); with ``spacing="linear"`` the mean over equally spaced ones, the average
    over frequency itself, which weighs the band's top decade most.

    Parameters
    ----------
    p : LoopParams
        The loop.
    band : (float, float)
        w_lo, w_hi [rad/s], 0 < w_lo < w_hi <= pi/T.
    points : int
        Frequencies of the grid.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).
    spacing : {"log", "linear"}
        The grid's spacing.

    Returns
    -------
    float
        [dB^2]; ``inf`` where Yv is s/0 (Bc = Kc = 0 as printed).
    """
    if not 0.0 < band[0] < band[1] <= math.pi / p.T * (1 + 1e-12):
        raise ValueError(f"dB band {band[0]:g}-{band[1]:g} rad/s: expected 0 < LOW < HIGH <= "
                         f"the Nyquist frequency {math.pi / p.T:g} rad/s")
    if virtual_coefficients(p, reading) == (0.0, 0.0):
        return math.inf
    if spacing not in ("log", "linear"):
        raise ValueError(f"dB grid spacing {spacing!r}: expected 'log' or 'linear'")
    w = (np.geomspace if spacing == "log" else np.linspace)(band[0], band[1], points)
    d = 20 * np.log10(np.abs(sampled_data_admittance(p, w))
                      / np.abs(virtual_admittance(p, w, reading)))
    return float(np.mean(d**2))


def discrete_virtual_admittance(p: LoopParams, reading: str = "wall") -> control.TransferFunction:
    """Yv discretized exactly for an input held over each step (ZOH), as the operator acts.

    Parameters
    ----------
    p : LoopParams
        The loop.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).

    Returns
    -------
    control.TransferFunction
        Discrete, sample time ``p.T``.

    Raises
    ------
    ValueError
        An unknown reading, or a Yv that grows like s (B = 0, or Bc = 0 as printed).
    """
    damping, stiffness = virtual_coefficients(p, reading)
    if damping == 0.0:
        raise ValueError(f"Yv of the '{reading}' reading is improper here (it grows like s): "
                         "no discrete Yv, and J is infinite")
    # s/(Bc s) as printed with Kc = 0 is the constant 1/Bc: its common factor cancelled, so
    # the discrete Yv has no 0/0 at z = 1 (omega = 0)
    import control

    cont = control.tf([1.0, 0.0], [damping, stiffness])
    return control.minreal(control.sample_system(cont, p.T, method="zoh"), verbose=False)


def index_time_domain(p: LoopParams, force: np.ndarray, v_h: np.ndarray,
                      reading: str = "wall") -> float:
    """Eq. 11: J = int (v_v - v_h)^2 dt on a recorded run.

    v_v is the response of the discrete Yv to the same sampled force, and the integral is the
    sum over the samples times T.

    Parameters
    ----------
    p : LoopParams
        The loop.
    force : array_like
        The operator force samples F_h[k] [N], each held over its step.
    v_h : array_like
        The handle velocity samples v[k] [m/s] of the same run.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).

    Returns
    -------
    float
        J [m^2/s].
    """
    if _yv_grows(p, reading):
        return math.inf
    return _squared_error(p, discrete_virtual_admittance(p, reading), force, v_h)


def position_error(p: LoopParams, force: np.ndarray, x_h: np.ndarray,
                   reading: str = "wall") -> float:
    """Eq. 11 on positions: int (x_v - x_h)^2 dt on a recorded run, the ISE of the handle's
    position against the virtual wall's, x_v = (Yv / s) F_h.

    Unlike the velocity error it weighs the low frequencies, where a step's error lies.

    Parameters
    ----------
    p : LoopParams
        The loop.
    force : array_like
        The operator force samples F_h[k] [N], each held over its step.
    x_h : array_like
        The handle position samples x[k] [m] of the same run.
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``): Yv / s is 1/(Bs + K), or 1/(Bc s + Kc).

    Returns
    -------
    float
        The ISE [m^2 s]; ``inf`` where Yv / s is improper (both of its coefficients 0).
    """
    damping, stiffness = virtual_coefficients(p, reading)
    if damping == 0.0 and stiffness == 0.0:
        return math.inf
    import control

    yv_over_s = control.sample_system(control.tf([1.0], [damping, stiffness]), p.T,
                                      method="zoh")
    return _squared_error(p, yv_over_s, force, x_h)


def index_parseval(p: LoopParams, amplitude: float, tau: float, reading: str = "wall",
                   points: int = 200001) -> float:
    """Eq. 12 for the input F_h[k] = amplitude exp(-kT/tau).

    The frequency-domain twin of ``index_time_domain`` on that input: Parseval for sequences,
    sum e_k^2 = (T/2 pi) int_{-pi/T}^{pi/T} |E(e^{jwT})|^2 dw, times T for the integral over time.

    Parameters
    ----------
    p : LoopParams
        The loop.
    amplitude : float
        The input's amplitude [N].
    tau : float
        Its time constant [s].
    reading : {"wall", "paper"}
        Which Yv (see ``virtual_admittance``).
    points : int
        Points of the frequency grid over the Nyquist band.

    Returns
    -------
    float
        J [m^2/s].
    """
    if _yv_grows(p, reading):
        return math.inf
    yv = discrete_virtual_admittance(p, reading)
    w = np.linspace(0.0, math.pi / p.T, points)
    z = np.exp(1j * w * p.T)
    f = amplitude / (1.0 - math.exp(-p.T / tau) / z)
    num, den = (np.asarray(c, dtype=float).ravel() for c in (yv.num[0][0], yv.den[0][0]))
    err = np.polyval(num, z) / np.polyval(den, z) - sampled_data_admittance(p, w)
    return float(p.T**2 / math.pi * integrate.trapezoid(np.abs(f * err) ** 2, w))
