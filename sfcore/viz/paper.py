"""All of the paper's figures for the reference case, and its meshcat scene, in one call."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..experiments import PAPER, reference_line, reference_plan
from ..model import Arm
from ..simulation import monte_carlo
from .figures import (
    fig_batting_averages,
    fig_error_clouds,
    fig_loci_and_torque,
    fig_miss_distances,
    fig_singular_vectors,
    save,
)
from .scene import scene_for


def write_paper_figures(out_dir: str | Path, trials: int = 500, seed: int = 0, html: bool = True) -> list[Path]:
    """Write Figs. 3, 4, 6, 7, 8, the batting averages (PNG and SVG) and ``scene.html``.

    Args:
        out_dir: Folder to write into.
        trials: Monte Carlo trials for Figs. 4, 7, 8 and the batting averages.
        seed: Noise seed.
        html: Also export the meshcat scene of the planned motion.

    Returns:
        The files written.
    """
    out = Path(out_dir)
    arm = Arm.sr402dd()
    line, plan = reference_line(arm), reference_plan(arm)
    target = np.asarray(PAPER.ph)
    written = []
    fig3 = fig_singular_vectors(arm, line, (0.0, *PAPER.sample_times), "Fig. 3: singular vectors, straight line")
    written += save(fig3, out / "fig3_line_singular_vectors")
    direction = monte_carlo(arm, line, PAPER.noise_var_direction, trials, seed=seed, progress=False)
    written += save(fig_error_clouds(arm, direction, PAPER.sample_times,
                                     f"Fig. 4: error clouds ({trials} trials, 9 N²m²) and $u_{{N1}}$"),
                    out / "fig4_error_clouds")
    plan_times = np.linspace(0.0, plan.hit_time or plan.duration, 6)
    written += save(fig_singular_vectors(arm, plan, plan_times, "Fig. 6: planned motion and singular vectors"),
                    out / "fig6_planned_singular_vectors")
    hit_planned = monte_carlo(arm, plan, PAPER.noise_var_hitting, trials, seed=seed, progress=False)
    hit_line = monte_carlo(arm, line, PAPER.noise_var_hitting, trials, seed=seed, progress=False)
    written += save(fig_loci_and_torque(arm, hit_planned, target, PAPER.hit_radius,
                                        "Fig. 7: planned motion, 25 N²m²"), out / "fig7_planned_loci")
    written += save(fig_loci_and_torque(arm, hit_line, target, PAPER.hit_radius,
                                        "Fig. 8: straight line, 25 N²m²"), out / "fig8_line_loci")
    rates = {"planned": hit_planned.hit_rate(target, PAPER.hit_radius),
             "straight_line": hit_line.hit_rate(target, PAPER.hit_radius)}
    reference = {"planned": PAPER.batting_average_planned, "straight_line": PAPER.batting_average_line}
    written += save(fig_batting_averages(rates, reference), out / "batting_averages")
    written += save(fig_miss_distances({"planned": hit_planned, "straight_line": hit_line}, target, PAPER.hit_radius),
                    out / "miss_distances")
    if html:
        scene = scene_for(arm, plan, rollouts=hit_planned, target=target, radius=PAPER.hit_radius)
        try:
            written.append(scene.save_html(out / "scene.html"))
        finally:
            scene.close()
    return written


def write_prediction_figures(out_dir: str | Path, trials: int = 2000, seed: int = 0) -> list[Path]:
    """Predicted ellipses over the sampled clouds for the section III-B line and the section V
    plan (PNG, SVG), and the planned motion's scene with the predicted ellipses (HTML).
    """
    from ..prediction import propagate_covariance
    from .figures import fig_predicted_ellipses

    out = Path(out_dir)
    arm = Arm.sr402dd()
    written: list[Path] = []
    cases = (("line", reference_line(arm), PAPER.noise_var_direction, PAPER.sample_times),
             ("planned", reference_plan(arm), PAPER.noise_var_hitting, (0.08, 0.149, 0.2, 0.3, 0.4)))
    for name, trajectory, variance, times in cases:
        rollouts = monte_carlo(arm, trajectory, variance, trials, seed=seed, progress=False)
        predictions = {m: propagate_covariance(arm, trajectory, variance, method=m) for m in ("linear", "unscented")}
        fig = fig_predicted_ellipses(arm, rollouts, predictions, times,
                                     f"{name}, {variance:g} N²m², {trials} trials: predicted vs sampled")
        written += save(fig, out / f"prediction_{name}")
        if name == "planned":
            scene = scene_for(arm, trajectory, target=np.asarray(PAPER.ph), radius=PAPER.hit_radius)
            try:
                scene.add_error_ellipses(trajectory, predictions["unscented"].covariance, times)
                written.append(scene.save_html(out / "prediction_scene.html"))
            finally:
                scene.close()
    return written
