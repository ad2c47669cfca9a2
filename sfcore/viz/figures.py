"""The paper's figures of one motion with matplotlib (headless): Figs. 3, 4, 6, 7, 8; the figures
that compare a run's motions are in `sfcore.viz.run_figures`.

Planar arms are drawn in their output plane; 3-D arms in their first two output axes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..controllability import output_controllability_along
from ..model import Arm
from ..simulation import Rollouts
from ..statistics import error_clouds
from ..trajectory import Trajectory

#: Colours used throughout sfcore's pictures (matplotlib and meshcat alike).
COLORS = {
    "path": "#222222",
    "glyph": "#e6007e",  # singular-vector glyphs: magenta, which nothing else uses
    "arm": "#4a6fa5",
    "ball": "#d62728",
    "loci": "#1f77b4",
    "line": "#ff7f0e",
    "prediction": "#2ca02c",  # predicted error ellipses: green, far from the glyphs' magenta
}


View = tuple[int, int]


def views(arm: Arm) -> list[View]:
    """The projections a figure shows, as pairs of output indices: the plane of a planar arm
    (``m = 2``), or the three planes xy, xz and yz of a 3-D arm.
    """
    return [(0, 1)] if arm.m == 2 else [(0, 1), (0, 2), (1, 2)]


def _plane(arm: Arm, points: np.ndarray, view: View = (0, 1)) -> np.ndarray:
    """Two output coordinates (the projection ``view``) of points ``(..., m)``."""
    return np.asarray(points)[..., list(view)]


def _axes_labels(ax: Axes, arm: Arm, view: View = (0, 1), unit: str = "m", prefix: str = "") -> None:
    ax.set_xlabel(f"{prefix}{arm.axes[view[0]]} [{unit}]")
    ax.set_ylabel(f"{prefix}{arm.axes[view[1]]} [{unit}]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)


def _legend_below(fig: Figure, ax: Axes, columns: int = 4) -> None:
    """The figure's legend under the axes, off the data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        legend = fig.legend(handles, labels, loc="lower center", ncol=min(columns, len(handles)), fontsize=8,
                            frameon=False)
        # leave the legend's own height under the axes (measured, so long labels never overlap them);
        # the legend alone is laid out for it, not the whole figure
        height = legend.get_window_extent().height / fig.bbox.height
        fig.tight_layout(rect=(0.0, min(0.6, height + 0.01), 1.0, 1.0))


def draw_arm(ax: Axes, arm: Arm, q: np.ndarray, alpha: float = 1.0, view: View = (0, 1)) -> None:
    """Draw the arm's links as a polyline from the base through every joint to the tip."""
    pts = arm.joint_positions(q)[:, list(arm.axes_index)]
    base = np.zeros((1, arm.m))
    chain = _plane(arm, np.vstack([base, pts]), view)
    ax.plot(chain[:, 0], chain[:, 1], "-o", color=COLORS["arm"], lw=2.5, ms=3, alpha=alpha)


def draw_singular_vectors(ax: Axes, arm: Arm, trajectory: Trajectory, times: Sequence[float] | np.ndarray,
                          length: float = 0.03, label: bool = True, view: View = (0, 1)) -> None:
    """Segments through the end point along ±u_N1, of half-length ``length`` [m]."""
    idx = trajectory.index_at(np.asarray(times))
    u1 = output_controllability_along(arm, trajectory.q[idx]).u1
    for row, k in enumerate(idx):
        centre, d = _plane(arm, trajectory.p[k], view), _plane(arm, u1[row], view) * length
        ax.plot([centre[0] - d[0], centre[0] + d[0]], [centre[1] - d[1], centre[1] + d[1]],
                color=COLORS["glyph"], lw=2, label="singular vector $u_{N1}$" if (label and row == 0) else None)


def draw_ball(ax: Axes, target: np.ndarray, radius: float, ball_radius: float | None = None,
              view: View = (0, 1)) -> None:
    """The ball (filled) and the hit radius (dashed)."""
    centre = (float(target[view[0]]), float(target[view[1]]))
    if ball_radius:
        ax.add_patch(Circle(centre, ball_radius, color=COLORS["ball"], alpha=0.6, label="ball"))
    ax.add_patch(Circle(centre, radius, fill=False, ls="--", color=COLORS["ball"], label="hit radius"))


def _status(trajectory: Trajectory) -> str:
    """The plan's status for a title: nothing when it is ``ok``, else ``[joint_limit]`` etc."""
    return "" if trajectory.status == "ok" else f" [{trajectory.status}]"


def fig_singular_vectors(arm: Arm, trajectory: Trajectory, times: Sequence[float] | np.ndarray, title: str) -> Figure:
    """Figs. 3 and 6: the arm and the singular vectors at a few times along a motion (a 3-D arm
    in three projections).
    """
    planes = views(arm)
    fig, axes = plt.subplots(1, len(planes), figsize=(5.5 * len(planes), 5.4), squeeze=False)
    dense = np.linspace(0, trajectory.duration, 25)
    for ax, view in zip(axes[0], planes):
        for k in trajectory.index_at(np.asarray(times)):
            draw_arm(ax, arm, trajectory.q[k], alpha=0.35, view=view)
        path = _plane(arm, trajectory.p, view)
        draw_singular_vectors(ax, arm, trajectory, dense, length=0.012, label=False, view=view)
        draw_singular_vectors(ax, arm, trajectory, times, view=view)
        ax.plot(path[:, 0], path[:, 1], color=COLORS["path"], lw=1.5, label="end-point path", zorder=3)
        if trajectory.target is not None:
            goal = _plane(arm, trajectory.target, view)
            ax.plot(goal[0], goal[1], "x", color=COLORS["ball"], ms=8, label="goal", zorder=4)
        _axes_labels(ax, arm, view)
    fig.suptitle(title + _status(trajectory))
    _legend_below(fig, axes[0][0])
    return fig


def _half_width(errors_mm: np.ndarray) -> float:
    """A shared axis half-width [mm] that holds every sample: the largest finite error, 5 % more,
    rounded up to a round number.
    """
    largest = float(np.nanmax(np.abs(errors_mm))) if np.isfinite(errors_mm).any() else 1.0
    step = 10 ** np.floor(np.log10(1.05 * largest)) / 2
    return float(step * np.ceil(1.05 * largest / step))


def fig_error_clouds(arm: Arm, rollouts: Rollouts, times: Sequence[float] | np.ndarray, title: str,
                     half_width: float | None = None) -> Figure:
    """Fig. 4: the end-point error samples at each time, with the singular-vector line (one row
    per projection of a 3-D arm); ``half_width`` [m] of every panel, default: all samples fit.
    """
    clouds = error_clouds(arm, rollouts, times)
    planes = views(arm)
    width = _half_width(1e3 * clouds.errors) if half_width is None else 1e3 * half_width
    fig, axes = plt.subplots(len(planes), len(times), figsize=(2.6 * len(times), 3.3 * len(planes)), squeeze=False)
    for row, view in enumerate(planes):
        for i, ax in enumerate(axes[row]):
            err = _plane(arm, clouds.errors[:, i], view) * 1e3
            ax.plot(err[:, 0], err[:, 1], "x", color=COLORS["loci"], ms=3, alpha=0.5,
                    label="error samples" if i == 0 else None)
            d = _plane(arm, clouds.u1[i], view) * width
            ax.plot([-d[0], d[0]], [-d[1], d[1]], color=COLORS["glyph"], lw=2,
                    label="singular vector $u_{N1}$" if i == 0 else None)
            ax.set_xlim(-width, width)
            ax.set_ylim(-width, width)
            ax.set_aspect("equal")
            if row == 0:
                ax.set_title(f"t = {clouds.times[i]:.2f} s\n{clouds.angle_to_u1[i]:.1f}° to $u_{{N1}}$", fontsize=9)
            ax.set_xlabel(f"δ{arm.axes[view[0]]} [mm]", fontsize=8)
            if i == 0:
                ax.set_ylabel(f"δ{arm.axes[view[1]]} [mm]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
    fig.suptitle(title + _status(rollouts.nominal), fontsize=10)
    _legend_below(fig, axes[0][0])
    return fig


def _ellipse(centre: np.ndarray, cov: np.ndarray, n_sigma: float, points: int = 73) -> np.ndarray:
    """Points ``(points, 2)`` of the n-sigma ellipse of a 2x2 covariance."""
    eigval, eigvec = np.linalg.eigh(cov)
    angle = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(angle), np.sin(angle)], axis=1) * (n_sigma * np.sqrt(np.maximum(eigval, 0.0)))
    return centre + circle @ eigvec.T


def fig_predicted_ellipses(arm: Arm, rollouts: Rollouts, predictions: Mapping[str, Any],
                           times: Sequence[float] | np.ndarray, title: str, n_sigma: float = 2.0,
                           half_width: float | None = None) -> Figure:
    """Predicted 2-sigma ellipses (one per prediction method) over the sampled error clouds (the
    first projection of a 3-D arm); ``half_width`` [m], default: every sample fits.
    """
    idx = rollouts.nominal.index_at(np.asarray(times))
    if half_width is None:
        half_width = 1e-3 * _half_width(1e3 * (rollouts.p[:, idx] - rollouts.nominal.p[idx]))
    fig, axes = plt.subplots(1, len(idx), figsize=(2.6 * len(idx), 3.3), squeeze=False)
    styles = {"linear": ("#9467bd", "--"), "unscented": (COLORS["prediction"], "-")}
    for i, (ax, k) in enumerate(zip(axes[0], idx)):
        err = _plane(arm, rollouts.p[:, k] - rollouts.nominal.p[k]) * 1e3
        ax.plot(err[:, 0], err[:, 1], ".", color=COLORS["loci"], ms=1.5, alpha=0.4)
        sample = _ellipse(err.mean(axis=0), np.cov(err.T), n_sigma)
        ax.plot(sample[:, 0], sample[:, 1], color=COLORS["path"], lw=1, label="sample covariance")
        for name, prediction in predictions.items():
            color, style = styles.get(name, ("#8c564b", ":"))
            centre = _plane(arm, prediction.mean[k]) * 1e3
            ring = _ellipse(centre, prediction.covariance[k][:2, :2] * 1e6, n_sigma)
            ax.plot(ring[:, 0], ring[:, 1], style, color=color, lw=1.5, label=f"predicted, {name}")
        ax.set_xlim(-half_width * 1e3, half_width * 1e3)
        ax.set_ylim(-half_width * 1e3, half_width * 1e3)
        ax.set_aspect("equal")
        ax.set_title(f"t = {rollouts.nominal.t[k]:.2f} s", fontsize=9)
        ax.set_xlabel("δx [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.set_ylabel("δy [mm]", fontsize=8)
    fig.suptitle(f"{title} ({n_sigma:g}-sigma ellipses)", fontsize=10)
    _legend_below(fig, axes[0][0])
    return fig


def fig_batting_against_radius(panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], radius: float,
                               title: str) -> Figure:
    """The batting average against the ball's radius, one panel per case: each curve a name and
    ``(radii [m], batting average)``, the sampled one named ``"Monte Carlo"``; ``radius`` [m] the
    task's ball, marked.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.3), squeeze=False)
    styles = {"Monte Carlo": (COLORS["path"], "-", 2.5)}
    others = [("#d62728", "--", 1.5), ("#9467bd", ":", 1.8), ("#8c564b", "-.", 1.5)]
    for i, (ax, (case, curves)) in enumerate(zip(axes[0], panels.items())):
        extra = iter(others)
        for name, (radii, share) in curves.items():
            color, style, width = styles.get(name) or next(extra)
            ax.plot(1e3 * np.asarray(radii), 100 * np.asarray(share), style, color=color, lw=width, label=name)
        ax.axvline(1e3 * radius, color="0.5", lw=0.8)
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("ball radius [mm]", fontsize=8)
        ax.set_ylim(0, 100)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.set_ylabel("batting average [%]", fontsize=8)
    fig.suptitle(title, fontsize=10)
    _legend_below(fig, axes[0][0])
    return fig


def fig_loci_and_torque(arm: Arm, rollouts: Rollouts, target: np.ndarray, radius: float, title: str,
                        max_loci: int = 50, ball_radius: float | None = 0.005) -> Figure:
    """Figs. 7 and 8: (a) noisy end-point loci around the nominal path (a 3-D arm in three
    projections), (b) nominal torques.
    """
    planes = views(arm)
    rows, cols = (1, 2) if len(planes) == 1 else (2, 2)  # a 3-D arm: three projections and the torques
    fig, grid = plt.subplots(rows, cols, figsize=(10, 4.8 * rows), squeeze=False)
    axes = [list(grid.ravel())]
    nominal = rollouts.nominal
    rate = rollouts.hit_rate(target, radius)
    for ax, view in zip(axes[0], planes):
        for trial in range(min(max_loci, rollouts.trials)):
            locus = _plane(arm, rollouts.p[trial], view)
            ax.plot(locus[:, 0], locus[:, 1], color=COLORS["loci"], lw=0.6, alpha=0.35,
                    label="noisy loci" if trial == 0 else None)
        path = _plane(arm, nominal.p, view)
        ax.plot(path[:, 0], path[:, 1], color=COLORS["path"], lw=2, label="nominal")
        draw_ball(ax, np.asarray(target), radius, ball_radius, view)
        _axes_labels(ax, arm, view)
    axes[0][0].set_title(f"(a) end-point loci: hit {100 * rate.rate:.0f} % of {rate.trials}", fontsize=10)
    ax_tau = axes[0][-1]
    for j in range(arm.n):
        ax_tau.plot(nominal.t, nominal.tau[:, j], lw=1.5, label=f"τ{j + 1}")
    if nominal.hit_time is not None:
        ax_tau.axvline(nominal.hit_time, color=COLORS["ball"], ls="--", lw=1, label="hit $t_h$")
    ax_tau.set_xlabel("t [s]")
    ax_tau.set_ylabel("nominal torque [N m]")
    ax_tau.set_title("(b) input torque", fontsize=10)
    ax_tau.grid(True, alpha=0.3)
    ax_tau.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title + _status(nominal), fontsize=11)
    _legend_below(fig, axes[0][0])
    return fig


def save(fig: Figure, path: Path, formats: Sequence[str] = ("png", "svg"), dpi: int = 110) -> list[Path]:
    """Save a figure as PNG and SVG next to each other; close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        target = path.with_suffix("." + fmt)
        fig.savefig(target, dpi=dpi)
        out.append(target)
    plt.close(fig)
    return out


#: Readable names and units of swept config keys (the last part of the dotted key).
_KEY_LABELS = {"k_s": "k_s, singular-direction gain [N/m]", "k_h": "k_h, attraction [N]",
               "k_d": "k_d, damping [N s/m]", "variance": "noise variance [N²m²]",
               "trials": "trials", "duration": "duration [s]", "hit_time": "hit time [s]",
               "gramian_horizon": "Gramian horizon [s]", "period": "noise period [s]"}


def _axis_label(key: str) -> str:
    """``motions.planned.k_s`` -> ``k_s, singular-direction gain [N/m] (motions.planned.k_s)``."""
    label = _KEY_LABELS.get(key.rsplit(".", 1)[-1])
    return f"{label} ({key})" if label else key


def sweep_heatmaps(rows: Sequence[Mapping[str, Any]], keys: Sequence[str], motions: Sequence[str],
                   out_dir: Path) -> list[Path]:
    """Heat maps of the batting average over two swept keys, one per motion."""
    x_key, y_key = keys
    xs = sorted({row[x_key] for row in rows}, key=float)
    ys = sorted({row[y_key] for row in rows}, key=float)
    written = []
    for motion in motions:
        grid = np.full((len(ys), len(xs)), np.nan)
        for row in rows:
            grid[ys.index(row[y_key]), xs.index(row[x_key])] = row[f"{motion}.batting_average"]
        fig, ax = plt.subplots(figsize=(5.2, 4.2))
        image = ax.imshow(100 * grid, origin="lower", cmap="viridis", vmin=0, vmax=100, aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):  # exact values: 99.5 is not 100
                ax.text(j, i, f"{100 * value:.1f}", ha="center", va="center",
                        color="white" if value < 0.6 else "black", fontsize=8)
        ax.set_xlabel(_axis_label(x_key))
        ax.set_ylabel(_axis_label(y_key))
        ax.set_title(f"batting average of '{motion}' [%]")
        fig.colorbar(image, ax=ax)
        fig.tight_layout()
        written += save(fig, out_dir / f"heatmap_{motion}", formats=("png",))
    return written
