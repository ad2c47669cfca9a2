"""Figures of the studies over many runs: the batting average against the feedback bandwidth."""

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
