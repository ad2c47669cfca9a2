"""The figures that compare a run's motions: batting averages, miss distances, the error's axis
along the paths, and `write_run_figures`, which writes a run's figures. Any number of motions,
with long names: each motion has its own colour and line style (`motion_styles`), so that paths
drawn over each other (a time-matched line on the paper's line) are told apart.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from ..batting import HitRate
from ..model import Arm
from ..simulation import Rollouts
from ..trajectory import Trajectory
from .figures import (
    _axes_labels,
    _legend_below,
    _plane,
    draw_ball,
    fig_loci_and_torque,
    fig_singular_vectors,
    save,
    views,
)

#: Line styles that tell apart motions of one colour family: solid, dashed, dotted, dash-dot.
LINE_STYLES = ("-", (0, (5, 2)), (0, (1.5, 1.5)), (0, (6, 2, 1.5, 2)))


def motion_styles(count: int) -> list[tuple[Any, Any]]:
    """A (colour, line style) per motion, all different: tab10's colours, then tab20's, then a
    colour map sampled; the line style cycles with the motion's number, so that a motion drawn
    over another in the same place still shows.
    """
    if count <= 10:
        colors = [colormaps["tab10"](i) for i in range(count)]
    elif count <= 20:
        colors = [colormaps["tab20"](i) for i in range(count)]
    else:
        colors = [colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, count)]
    return [(color, LINE_STYLES[i % len(LINE_STYLES)]) for i, color in enumerate(colors)]


def _label(name: str, width: int = 22) -> str:
    """A motion's name as the table has it, wrapped at its underscores to ``width`` characters."""
    return "\n".join(textwrap.wrap(name.replace("_", "_ "), width)).replace("_ ", "_") or name


def fig_batting_averages(rates: Mapping[str, HitRate], reference: Mapping[str, float] | None = None) -> Figure:
    """Bar chart of batting averages with 95 % intervals, beside published values; the figure
    widens with the motions (an inch each) and their names are wrapped to fit under their bars.

    Args:
        rates: Motion name -> `sfcore.HitRate`.
        reference: Motion name -> published batting average.
    """
    names = list(rates)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.0 * len(names) + 1.2), 4.2))
    x = np.arange(len(names))
    values = np.array([rates[n].rate for n in names])
    err = np.clip([[rates[n].rate - rates[n].low for n in names], [rates[n].high - rates[n].rate for n in names]],
                  0.0, None)
    ax.bar(x - 0.18, 100 * values, 0.36, yerr=100 * err, capsize=4, color="#1f77b4",
           label=f"sfcore ({rates[names[0]].trials} trials)")
    if reference:
        ax.bar(x + 0.18, [100 * reference.get(n, np.nan) for n in names], 0.36, color="#aaaaaa", label="paper")
    ax.set_xticks(x, [_label(n, 11) for n in names], fontsize=8)  # an inch a bar: wrapped names fit under it
    ax.set_ylabel("batting average [%]")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def fig_miss_distances(rollouts: Mapping[str, Rollouts], target: np.ndarray, radius: float) -> Figure:
    """Histogram of each trial's closest approach to the ball, one curve per motion (every
    motion, each in its own colour and line style), the legend under the axes.
    """
    fig, ax = plt.subplots(figsize=(6.0, 3.8 + 0.2 * len(rollouts) / 2))
    misses = {name: 1e3 * r.miss_distance(target) for name, r in rollouts.items()}
    top = max(float(np.percentile(m, 99)) for m in misses.values())
    bins = np.linspace(0.0, max(top, 2e3 * radius), 50).tolist()
    for (name, miss), (color, style) in zip(misses.items(), motion_styles(len(misses)), strict=True):
        ax.hist(miss, bins=bins, histtype="step", lw=1.6, color=color, ls=style, label=name)  # as the table names it
    ax.axvline(1e3 * radius, color="#d62728", ls="--", lw=1.2, label=f"hit radius {1e3 * radius:g} mm")
    ax.set_xlabel("closest approach to the ball centre [mm]")
    ax.set_ylabel("trials")
    ax.grid(True, alpha=0.3)
    _legend_below(fig, ax, columns=2)
    return fig


def fig_error_along_paths(arm: Arm, rollouts: Mapping[str, Rollouts], target: np.ndarray, radius: float,
                          samples: int = 8) -> Figure:
    """Each motion's path with the Monte Carlo cloud's principal axis at ``samples`` times up to
    the hit (for a motion without one, its closest approach to ``target``), drawn to scale (± 2
    standard deviations along it), one panel per projection; the legend gives each motion's
    mean angle between that axis and the path before the hit. Paths that coincide (a
    time-matched line on the line it was retimed from) are told apart by their line styles.
    """
    planes = views(arm)
    # a planar arm's one panel needs the width of its legend and title too (it was a sliver), and
    # each legend row its height
    columns = 1 if len(planes) == 1 else 2
    rows = -(-(len(rollouts) + 1) // columns)
    fig, axes = plt.subplots(1, len(planes), figsize=(max(6.5, 4.2 * len(planes)), 4.4 + 0.22 * rows),
                             squeeze=False)
    for (name, run), (color, style) in zip(rollouts.items(), motion_styles(len(rollouts)), strict=True):
        nominal = run.nominal
        end = (int(nominal.index_at(nominal.hit_time)[0]) if nominal.hit_time is not None  # else the closest approach
               else int(np.argmin(np.linalg.norm(nominal.p - target, axis=1))))
        ks = np.unique(np.linspace(end / samples, end, samples).astype(int))
        errors = run.p[:, ks].astype(float) - nominal.p[ks]
        eigval, eigvec = np.linalg.eigh(np.stack([np.cov(e[np.all(np.isfinite(e), axis=1)].T)
                                                  for e in errors.transpose(1, 0, 2)]))
        axis, std = eigvec[:, :, -1], np.sqrt(np.maximum(eigval[:, -1], 0.0))
        tangent = nominal.p_dot[ks] / np.maximum(np.linalg.norm(nominal.p_dot[ks], axis=1, keepdims=True), 1e-12)
        angle = np.degrees(np.arccos(np.clip(np.abs(np.sum(axis * tangent, axis=1)), 0.0, 1.0)))
        for ax, view in zip(axes[0], planes):
            path = _plane(arm, nominal.p[: end + 1], view)
            ax.plot(path[:, 0], path[:, 1], color=color, ls=style, lw=1.4,
                    label=f"{name}: axis {np.mean(angle):.0f}° off the path on average" if view == planes[0] else None)
            for centre, half in zip(_plane(arm, nominal.p[ks], view), _plane(arm, 2 * std[:, None] * axis, view)):
                ax.plot([centre[0] - half[0], centre[0] + half[0]], [centre[1] - half[1], centre[1] + half[1]],
                        color=color, lw=2.5, alpha=0.8, solid_capstyle="round")
    for ax, view in zip(axes[0], planes):
        draw_ball(ax, target, radius, view=view)
        _axes_labels(ax, arm, view)
    fig.suptitle("the error's principal axis along each path (± 2 std, to scale) up to the hit", fontsize=10)
    _legend_below(fig, axes[0][0], columns=columns)
    return fig


def write_run_figures(arm: Arm, trajectories: Mapping[str, Trajectory], rollouts: Mapping[str, Rollouts],
                      target: np.ndarray, radius: float, out_dir: Path,
                      paths: Sequence[str] | None = None) -> list[Path]:
    """The figures of one batch run: singular vectors, loci and torques per motion, batting
    averages, miss distances and the error along the paths of ``paths`` (default: all).
    """
    written: list[Path] = []
    for name, trajectory in trajectories.items():
        end = trajectory.hit_time if trajectory.hit_time is not None else trajectory.duration
        times = np.linspace(0.0, end, 6)
        written += save(fig_singular_vectors(arm, trajectory, times, f"{name}: singular vectors"),
                        out_dir / f"{name}_singular_vectors")
        written += save(fig_loci_and_torque(arm, rollouts[name], target, radius, name), out_dir / f"{name}_loci")
    rates = {name: r.hit_rate(target, radius) for name, r in rollouts.items()}
    written += save(fig_batting_averages(rates), out_dir / "batting_averages")
    written += save(fig_miss_distances(rollouts, target, radius), out_dir / "miss_distances")
    drawn = {name: rollouts[name] for name in (paths or rollouts)}
    written += save(fig_error_along_paths(arm, drawn, target, radius), out_dir / "error_along_paths")
    return written


