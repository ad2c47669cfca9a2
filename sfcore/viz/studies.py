"""Figures of the studies over many runs: the batting average against the feedback bandwidth, and
against the hit speed under constant and signal-dependent noise.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure


def fig_bandwidth(study: Mapping[str, Any]) -> Figure:
    """Batting average of the best planner and of the time-matched line against the feedback
    bandwidth, one panel per arm (`sfcore.runs.feedback_study.bandwidth_study`'s result), with
    95 % intervals; feed-forward is the leftmost point.
    """
    arms = list(study["arms"])
    fig, axes = plt.subplots(1, len(arms), figsize=(4.2 * len(arms), 3.6), squeeze=False, sharey=True)

    def label(controller: str) -> str:  # "feedforward", "computed_torque_2Hz" -> "2 Hz"
        return "feed-\nforward" if controller == "feedforward" else controller.rsplit("_", 1)[-1].replace("Hz", " Hz")
    for ax, arm in zip(axes[0], arms):
        rows = [r for r in study["arms"][arm] if "error" not in r]
        x = np.arange(len(rows))
        for key, colour, name in (("best", "tab:blue", "best planner"), ("line", "tab:grey", "time-matched line")):
            rate = np.array([r[key] for r in rows]) * 100
            ax.errorbar(x, rate[:, 0], yerr=[rate[:, 0] - rate[:, 1], rate[:, 2] - rate[:, 0]], color=colour,
                        marker="o", capsize=3, label=name)
        for xi, r in zip(x, rows):
            ax.annotate(r["best_planner"], (xi, 100 * r["best"][0]), textcoords="offset points", xytext=(0, 7),
                        ha="center", fontsize=7, color="tab:blue")
        ax.set_xticks(x, [label(r["controller"]) for r in rows])
        ax.set_xlim(-0.5, len(rows) - 0.5)  # room for the planners' names
        ax.set_title(arm)
        ax.set_xlabel("computed-torque bandwidth")
        ax.set_ylim(0, 105)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("batting average [%]")
    axes[0][-1].legend(loc="lower right", fontsize=8)
    fig.suptitle("The best planner against the time-matched line under computed torque "
                 "(each bandwidth's noise recalibrated so that its line hits 40 %)")
    fig.tight_layout()
    return fig


def fig_speed_accuracy(study: Mapping[str, Any]) -> Figure:
    """Batting average against the speed at the ball (in multiples of the mean speed), one panel
    per arm (`sfcore.runs.speed_accuracy.speed_accuracy`'s result): the aligned hit and the
    time-matched line under constant (solid) and signal-dependent (dashed) noise, with 95 %
    intervals, and the optimised hit's chosen speed (stars).
    """
    arms = list(study)
    fig, axes = plt.subplots(1, len(arms), figsize=(4.4 * len(arms), 3.8), squeeze=False, sharey=True)
    for ax, arm in zip(axes[0], arms):
        s = study[arm]
        for noise, style in (("constant", "-"), ("signal_dependent", "--")):
            for key, colour, name in (("aligned", "tab:green", "aligned hit"), ("line", "tab:grey", "line")):
                rows = [r for r in s["rows"] if r["noise"] == noise and r[key] is not None]  # in reach
                x = np.array([r["ratio"] for r in rows])
                rate = 100 * np.array([r[key] for r in rows])
                ax.errorbar(x, rate[:, 0], yerr=[rate[:, 0] - rate[:, 1], rate[:, 2] - rate[:, 0]], color=colour,
                            ls=style, marker="o", ms=3, capsize=2, label=f"{name}, {noise.replace('_', '-')}")
            if noise in s.get("optimised", {}):
                o = s["optimised"][noise]
                ax.plot(o["ratio"], 100 * o["rate"][0], marker="*", ms=13, ls="none", markeredgecolor="k",
                        color="tab:blue" if noise == "constant" else "white",
                        label=f"optimised hit, {noise.replace('_', '-')}")
        ax.set_xscale("log", base=2)
        ax.set_xticks([0.5, 1, 2, 4], ["0.5", "1", "2", "4"])
        ax.set_xlabel("speed at the ball / mean speed")
        ax.set_title(f"{arm} (mean {s['mean_speed']:.2f} m/s)")
        ax.set_ylim(0, 105)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("batting average [%]")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=8)
    fig.suptitle("Speed against accuracy: constant noise (solid) and signal-dependent noise, the same variance "
                 "at the mean speed (dashed)")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig
