"""The virtual coupling's two-port and Llewellyn's absolute stability (Adams & Hannaford,
"Stable haptic interaction with virtual environments", IEEE Trans. Robotics and Automation
15(3), 1999).

The two-port is the device, its loop (DOB, controller) and the coupling with its virtual tool,
between the hand (port 1) and the virtual environment (port 2), exactly as co-simulated. Both
ports take a force held over each step, the hand's F_h on the handle and the environment's
F_e on the tool, so the energy at each is exactly sum_k F_k (x_k+1 - x_k): the velocities are
the mean ones over the step, (x_k+1 - x_k)/T (as ``passivity.hand_port_margin`` takes the
hand's). The admittance parameters Y(e^{jwT}) map (F_h, F_e) to (v_h, v_e).

Llewellyn's conditions for Y: Re y11 >= 0, Re y22 >= 0 and
2 Re y11 Re y22 - Re(y12 y21) - |y12 y21| >= 0 at every frequency up to Nyquist: the coupled
display is then stable with any passive hand and any passive environment (both seen through
their held-force ports). They need the two-port itself stable with both ports force-driven.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm

from .admittance import discrete_response
from .loop import LoopParams
from .matrices import coupled_loop, loop_matrices, tool_step


@dataclass(frozen=True)
class Llewellyn:
    """The least value of each condition over frequency [N s/m]^-1 (or its square)."""

    re_y11: float
    re_y22: float
    cross: float  # 2 Re y11 Re y22 - Re(y12 y21) - |y12 y21|
    at: float  # [rad/s] where ``cross`` is least
    stable: bool  # the two-port with both ports force-driven (less its free translations)

    @property
    def absolutely_stable(self) -> bool:
        return self.stable and min(self.re_y11, self.re_y22, self.cross) >= 0.0


def two_port_matrices(p: LoopParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the two-port: inputs (F_h, F_e), outputs the mean velocities over the
    step (v_h, v_e); ``p.coupling`` required, ``p.K``, ``p.B`` (the wall) ignored."""
    if p.coupling is None:
        raise ValueError("the two-port needs a virtual coupling (LoopParams.coupling)")
    device = loop_matrices(replace(p, K=0.0, B=0.0, wall_fc=0.0, coupling=None),
                           command_input=True, expm=expm)
    A, b_hand, C = coupled_loop(*device, replace(p, K=0.0, B=0.0), expm=expm)
    n = device[0].shape[0]
    _, gamma = tool_step(p.coupling, p.T, expm)
    b_env = np.zeros(A.shape[0])
    b_env[n:n + 2] = gamma[:, 2]
    B = np.column_stack([b_hand, b_env])
    x = C[0]
    x_e = np.zeros(A.shape[0])
    x_e[n] = 1.0
    rows = np.vstack([x, x_e])
    return A, B, (rows @ A - rows) / p.T, rows @ B / p.T


def admittance_parameters(p: LoopParams, omega: np.ndarray) -> np.ndarray:
    """Y(e^{jwT}) at each frequency [rad/s]: shape (len(omega), 2, 2)."""
    A, B, C, D = two_port_matrices(p)
    z = np.exp(1j * np.asarray(omega, dtype=float) * p.T)
    y = np.empty((len(z), 2, 2), dtype=complex)
    for i in (0, 1):
        for j in (0, 1):
            y[:, i, j] = discrete_response(A, B[:, j], C[i], z) + D[i, j]
    return y


def llewellyn(p: LoopParams, points: int = 4000) -> Llewellyn:
    """Llewellyn's conditions on ``points`` frequencies log-spaced from 0.1 rad/s to
    Nyquist (see the module's docstring)."""
    poles = np.linalg.eigvals(two_port_matrices(p)[0])
    # the free translations (device and tool positions, z = 1) are not in the velocities
    stable = bool(np.all((abs(poles) < 1.0) | (abs(poles - 1.0) < 1e-7)))
    omega = np.geomspace(0.1, np.pi / p.T, points)
    y = admittance_parameters(p, omega)
    product = y[:, 0, 1] * y[:, 1, 0]
    cross = 2 * y[:, 0, 0].real * y[:, 1, 1].real - product.real - np.abs(product)
    k = int(np.argmin(cross))
    return Llewellyn(float(y[:, 0, 0].real.min()), float(y[:, 1, 1].real.min()),
                     float(cross[k]), float(omega[k]), stable)
