"""Plot a recording: joint positions against their references, modes as coloured bands."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bar.errors import BarError
from bar.record.reader import read_recording
from bar.topics import CONTROL_MODE, JOINT_COMMANDS, JOINT_STATES, PIANO_GOAL, PIANO_KEY_STATES

MODE_COLOURS = {
    "zero_torque": "#bdbdbd",
    "damping": "#90caf9",
    "standby": "#ffe082",
    "remote": "#a5d6a7",
    "locomotion": "#ce93d8",
    "finished": "#eeeeee",
    "mode_manager_failed": "#ef9a9a",
}
FALLBACK_COLOURS = ("#80cbc4", "#ffab91", "#b0bec5", "#f48fb1")


class PlotError(BarError):
    """A recording that cannot be plotted."""


def _series(rows: list[tuple[float, dict[str, Any]]], key: str) -> tuple[Any, Any, list[str]]:
    if not rows:
        return np.zeros(0), np.zeros((0, 0)), []
    names = rows[0][1].get("name") or rows[0][1].get("joint_names") or []
    t = np.array([r[0] for r in rows])
    values = np.array([[np.nan if v is None else v for v in r[1][key]] for r in rows], dtype=float)
    return t, values, list(names)


def mode_bands(
    rows: list[tuple[float, dict[str, Any]]], end: float
) -> list[tuple[float, float, str]]:
    """(start, end, state) spans from /control_mode messages (bar's JSON ``state``, or the
    ROS 2 String's ``mode``)."""
    bands: list[tuple[float, float, str]] = []
    for t, msg in rows:
        state = msg.get("state", msg.get("mode", ""))
        if bands and bands[-1][2] == state:
            continue
        if bands:
            bands[-1] = (bands[-1][0], t, bands[-1][2])
        bands.append((t, end, state))
    return bands


def plot_recording(
    path: str | Path, out: str | Path, joints: Sequence[str] | None = None, max_joints: int = 8,
    markers: Sequence[tuple[float, str]] = (),
) -> Path:
    """Draw ``path`` to a PNG at ``out``; return ``out``.

    ``markers`` are moments drawn as labelled vertical lines on every panel (``bar sim``
    marks when the simulated support was released).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    data = read_recording(path, (JOINT_STATES.name, JOINT_COMMANDS.name, CONTROL_MODE.name))
    t_q, q, names = _series(data.get(JOINT_STATES.name, []), "position")
    t_r, ref, ref_names = _series(data.get(JOINT_COMMANDS.name, []), "position")
    if not len(t_q):
        raise PlotError(f"{path} has no /lite/joint_states to plot")
    if joints:
        unknown = [j for j in joints if j not in names]
        if unknown:
            raise PlotError(f"joints {unknown} are not in the recording; it has {names}")
        chosen = [names.index(j) for j in joints]
    else:
        spread = np.nan_to_num(np.nanmax(q, axis=0) - np.nanmin(q, axis=0))
        if len(t_r) and ref_names == names:
            spread = spread + np.nan_to_num(np.nanmax(ref, axis=0) - np.nanmin(ref, axis=0))
        chosen = sorted(np.argsort(-spread)[:max_joints].tolist())
    end = float(max(t_q[-1], t_r[-1] if len(t_r) else 0.0))
    bands = mode_bands(data.get(CONTROL_MODE.name, []), end)
    rows = (len(chosen) + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(13, 2.3 * rows + 0.8), sharex=True, squeeze=False)
    colours: dict[str, str] = {}
    for state in dict.fromkeys(b[2] for b in bands):
        colours[state] = MODE_COLOURS.get(state, FALLBACK_COLOURS[len(colours) % 4])
    for ax, j in zip(axes.flat, chosen, strict=False):
        for start, stop, state in bands:
            ax.axvspan(start, stop, color=colours[state], alpha=0.5, lw=0)
        ax.plot(t_q, q[:, j], color="black", lw=1.2, label="measured")
        if len(t_r) and ref_names == names:
            ax.plot(t_r, ref[:, j], color="#d32f2f", lw=1.0, ls="--", label="reference")
        for t_mark, label in markers:
            ax.axvline(t_mark, color="#e65100", lw=1.2, ls=":", label=label)
        ax.set_title(names[j], fontsize=9)
        ax.set_ylabel("rad", fontsize=8)
        ax.tick_params(labelsize=8)
    for ax in axes.flat[len(chosen):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    handles = [Patch(color=c, alpha=0.5, label=s) for s, c in colours.items()]
    handles += axes.flat[0].get_legend_handles_labels()[0]
    fig.suptitle(Path(path).name, x=0.01, y=0.995, ha="left", fontsize=10)
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.985),
               ncol=min(len(handles), 8), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise PlotError(f"cannot write the plot {out}: {exc}") from None
    finally:
        plt.close(fig)
    return out


def _key_intervals(rows: list[tuple[float, dict[str, Any]]], threshold: float
                   ) -> dict[str, list[tuple[float, float]]]:
    """Per key name, the [start, end) spans where its value was at least ``threshold``."""
    spans: dict[str, list[tuple[float, float]]] = {}
    since: dict[str, float] = {}
    last = 0.0
    for t, msg in rows:
        last = t
        for name, value in zip(msg.get("name", []), msg.get("position", []), strict=False):
            down = value is not None and value >= threshold
            if down and name not in since:
                since[name] = t
            elif not down and name in since:
                spans.setdefault(name, []).append((since.pop(name), t))
    for name, start in since.items():
        spans.setdefault(name, []).append((start, last))
    return spans


def plot_piano_roll(path: str | Path, out: str | Path, threshold: float = 0.5) -> Path:
    """Draw a piano roll of ``path``: the song's goal (``/piano/goal``) against the keys
    played (``/piano/key_states`` at or above ``threshold``), one row per key; return ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_recording(path, (PIANO_KEY_STATES.name, PIANO_GOAL.name))
    keys = data.get(PIANO_KEY_STATES.name, [])
    if not keys:
        raise PlotError(f"{path} has no /piano/key_states: record a run on a piano scene "
                        "(bar sim CONFIG --record FILE.mcap)")
    goal = _key_intervals(data.get(PIANO_GOAL.name, []), 0.5)
    played = _key_intervals(keys, threshold)
    notes = sorted({int(n.rsplit("_", 1)[1]) for n in (*goal, *played)
                    if n.rsplit("_", 1)[-1].isdigit()})
    if not notes:
        raise PlotError(f"{path}: no key was wanted or pressed")
    fig, ax = plt.subplots(figsize=(12, 0.28 * len(notes) + 1.6))
    for row, note in enumerate(notes):
        name = f"key_{note}"
        for start, stop in goal.get(name, []):
            ax.add_patch(plt.Rectangle((start, row - 0.4), stop - start, 0.8,
                                       color="#90caf9", lw=0))
        for start, stop in played.get(name, []):
            ax.add_patch(plt.Rectangle((start, row - 0.18), stop - start, 0.36,
                                       color="#d32f2f", lw=0))
    names = ["C", "C♯", "D", "D♯", "E", "F", "F♯", "G", "G♯", "A", "A♯", "B"]
    ax.set_yticks(range(len(notes)))
    ax.set_yticklabels([f"{names[n % 12]}{n // 12 - 1} ({n})" for n in notes], fontsize=7)
    t_end = max(r[0] for r in keys)
    t_start = min((s for spans in (*goal.values(), *played.values()) for s, _ in spans),
                  default=0.0)
    ax.set_xlim(max(0.0, t_start - 0.5), t_end)
    ax.set_ylim(-0.7, len(notes) - 0.3)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_title(f"{Path(path).name}: song goal (blue) against keys played (red, at "
                 f"{threshold:g} of travel or more)", fontsize=9)
    fig.tight_layout()
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise PlotError(f"cannot write the plot {out}: {exc}") from None
    finally:
        plt.close(fig)
    return out
