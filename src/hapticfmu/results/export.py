"""Turn a recording into files other tools read: CSV tables and a plot."""

from __future__ import annotations

import csv
import fnmatch
from collections.abc import Sequence
from pathlib import Path

from .errors import ResultsFileError
from .reader import Recording


def to_csv(rec: Recording, out_dir: Path) -> list[Path]:
    """Write one CSV per component (time and its signals, units in the header) and log.csv.

    Parameters
    ----------
    rec : Recording
        A recording (``read``).
    out_dir : Path
        The folder to write into (made if needed).

    Returns
    -------
    list of Path
        The files written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    by_component: dict[str, list[str]] = {}
    for key in rec:
        by_component.setdefault(key.split(".", 1)[0], []).append(key)
    written = []
    for component, keys in by_component.items():
        path = out_dir / f"{component}.csv"
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["time [s]"] + [f"{k.split('.', 1)[1]} [{rec.units.get(k, '')}]"
                                            for k in keys])
            columns = [rec[k] for k in keys]
            for i, t in enumerate(rec.time):
                writer.writerow([repr(float(t))] + [repr(float(c[i])) for c in columns])
        written.append(path)
    if rec.log:
        path = out_dir / "log.csv"
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["time [s]", "level", "component", "message"])
            for entry in rec.log:
                writer.writerow([repr(entry.time_ns / 1e9), entry.level, entry.name,
                                 entry.message])
        written.append(path)
    return written


def select(rec: Recording, patterns: Sequence[str]) -> list[str]:
    """The signals matching ``component.variable`` patterns, in recording order.

    Parameters
    ----------
    rec : Recording
        A recording.
    patterns : sequence of str
        fnmatch patterns, e.g. ``"plant.*"``.

    Returns
    -------
    list of str
        The matching keys.

    Raises
    ------
    ResultsFileError
        A pattern matches no recorded signal.
    """
    keys = [k for k in rec if any(fnmatch.fnmatchcase(k, p) for p in patterns)]
    missing = [p for p in patterns if not any(fnmatch.fnmatchcase(k, p) for k in rec)]
    if missing:
        raise ResultsFileError(f"no recorded signal matches {', '.join(missing)} "
                               f"(recorded: {', '.join(rec)})")
    return keys


def plot(rec: Recording, keys: Sequence[str], out: Path, title: str = "",
         window: tuple[float, float] | None = None) -> Path:
    """Plot signals against time: one axis per unit, the signals of that unit on it.

    Parameters
    ----------
    rec : Recording
        A recording.
    keys : sequence of str
        The signals to plot (see ``select``).
    out : Path
        The PNG to write.
    title : str
        Above the first axis.
    window : (float, float), optional
        Only the samples from START to END [s].

    Returns
    -------
    Path
        ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = figure(rec, keys, title, window)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


STYLES = ("-", "--", ":", "-.")


def figure(rec: Recording, keys: Sequence[str], title: str = "",
           window: tuple[float, float] | None = None):
    """The matplotlib figure ``plot`` draws (see there for the parameters).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    groups: dict[str, list[str]] = {}
    for key in keys:
        groups.setdefault(rec.units.get(key, ""), []).append(key)
    shown = slice(None) if window is None else (rec.time >= window[0]) & (rec.time <= window[1])
    fig, axes = plt.subplots(len(groups), 1, sharex=True, squeeze=False,
                             figsize=(9.5, 2.6 * len(groups) + 0.6))
    for ax, (unit, members) in zip(axes[:, 0], groups.items()):
        for i, key in enumerate(members):  # a style each: a signal exactly on another shows
            ax.plot(rec.time[shown], rec[key][shown], label=key, linestyle=STYLES[i % 4],
                    linewidth=2.2 if i == 0 else 1.3)
        ax.set_ylabel(f"[{unit}]" if unit else "")
        ax.grid(True, alpha=0.3)
        # beside the axes, never over the data
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                  borderaxespad=0.0)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        axes[0, 0].set_title(title)
    fig.tight_layout()
    return fig
