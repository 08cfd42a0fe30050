"""Pictures that read: a signal drawn exactly over another still shows."""

from __future__ import annotations

import numpy as np

from hapticfmu.results.reader import Recording


def test_signals_of_one_axis_each_get_their_own_style():
    from hapticfmu.results.export import figure

    t = np.linspace(0.0, 1.0, 11)
    same = np.sin(t)
    rec = Recording(t, {"wall.F": same, "zoh.F": same.copy(), "dob.d_hat": -same,
                        "operator.F": 0 * t, "plant.x": t},
                    units={"wall.F": "N", "zoh.F": "N", "dob.d_hat": "N", "operator.F": "N",
                           "plant.x": "m"})
    fig = figure(rec, ["wall.F", "zoh.F", "dob.d_hat", "operator.F", "plant.x"])
    forces = fig.axes[0].get_lines()
    styles = [(line.get_linestyle(), line.get_linewidth()) for line in forces]
    assert len(forces) == 4 and len(set(styles)) == 4  # wall.F under zoh.F: still two lines
