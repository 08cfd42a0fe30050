"""The weight w1 of the transparency index J (Eq. 12): a low-pass, or the operator's band."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Weight:
    """The weight w1 of Eq. 12.

    ``kind == "lowpass"``: w1(j omega) = wc/(j omega + wc), wc = 2 pi ``high_hz`` (the paper's
    "low pass filter ranging from 40 to 80 Hz", read as first order). ``kind == "band"``: 1 for
    ``low_hz`` <= omega/(2 pi) <= ``high_hz``, 0 elsewhere: the error energy of an input whose
    spectrum is flat over the band and nothing outside it (the paper's operator force, "a
    frequency limited signal, whose range is from 12 Hz to 25 Hz").
    """

    kind: str = "lowpass"
    low_hz: float = 0.0  # [Hz] the band's bottom; 0 for the low-pass
    high_hz: float = 60.0  # [Hz] the low-pass's corner, or the band's top

    def __post_init__(self) -> None:
        if self.kind not in ("lowpass", "band"):
            raise ValueError(f"unknown weight kind '{self.kind}' (lowpass or band)")
        if not 0.0 < self.high_hz < math.inf or (
                self.kind == "band" and not 0.0 <= self.low_hz < self.high_hz):
            raise ValueError(f"weight {self.spec}: expected 0 < HZ, or 0 <= LOW < HIGH [Hz]")

    @property
    def spec(self) -> str:
        """As ``parse`` reads it: ``lowpass:60`` or ``band:12-25``."""
        if self.kind == "lowpass":
            return f"lowpass:{self.high_hz:g}"
        return f"band:{self.low_hz:g}-{self.high_hz:g}"

    @classmethod
    def parse(cls, spec: str) -> Weight:
        """``lowpass:HZ`` or ``band:LOW-HIGH`` [Hz]; ValueError naming ``spec`` otherwise."""
        kind, _, value = spec.strip().partition(":")
        low, _, high = value.partition("-") if kind == "band" else ("0", "", value)
        try:
            numbers = float(low), float(high)
        except ValueError:
            numbers = None
        if kind not in ("lowpass", "band") or numbers is None:
            raise ValueError(f"weight '{spec}': expected lowpass:HZ or band:LOW-HIGH [Hz], "
                             "e.g. lowpass:60 or band:12-25")
        return cls(kind, *numbers)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """w1(j omega) at each frequency [rad/s]."""
        w = np.asarray(omega, dtype=float)
        if self.kind == "lowpass":
            wc = 2.0 * math.pi * self.high_hz
            return wc / (1j * w + wc)
        inside = (w >= 2.0 * math.pi * self.low_hz) & (w <= 2.0 * math.pi * self.high_hz)
        return inside.astype(complex)
