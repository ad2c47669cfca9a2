"""Pictures: matplotlib figures of the paper and the meshcat scene. The only package that
imports matplotlib or meshcat.
"""

from .figures import (
    COLORS,
    fig_batting_against_radius,
    fig_error_clouds,
    fig_loci_and_torque,
    fig_predicted_ellipses,
    fig_singular_vectors,
    save,
    sweep_heatmaps,
)
from .run_figures import (
    fig_batting_averages,
    fig_error_along_paths,
    fig_miss_distances,
    motion_styles,
    write_run_figures,
)
from .scene import ArmScene, scene_for
from .studies import fig_bandwidth, fig_speed_accuracy

__all__ = [
    "COLORS",
    "ArmScene",
    "fig_bandwidth",
    "fig_batting_against_radius",
    "fig_batting_averages",
    "fig_error_along_paths",
    "fig_error_clouds",
    "fig_loci_and_torque",
    "fig_miss_distances",
    "fig_predicted_ellipses",
    "fig_singular_vectors",
    "fig_speed_accuracy",
    "motion_styles",
    "save",
    "scene_for",
    "sweep_heatmaps",
    "write_run_figures",
]
