"""Figures, the meshcat scene and its static HTML, and a headless-browser screenshot of it."""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest

import sfcore
from sfcore.runs.paper import write_paper_figures
from sfcore.viz import COLORS, scene_for

OUTPUT = Path(__file__).parent / "output"


@pytest.fixture(scope="module")
def paper_figures():
    return write_paper_figures(OUTPUT / "figures", trials=60, seed=0, html=True)


def test_paper_figures_are_written(paper_figures):
    names = {p.name for p in paper_figures}
    for stem in ("fig3_line_singular_vectors", "fig4_error_clouds", "fig6_planned_singular_vectors",
                 "fig7_planned_loci", "fig8_line_loci", "batting_averages", "miss_distances"):
        assert f"{stem}.png" in names and f"{stem}.svg" in names
    for path in paper_figures:
        if path.suffix == ".png":
            image = matplotlib.image.imread(path)
            assert min(image.shape[:2]) >= 200 and image[..., :3].std() > 0.02, path.name  # drawn on, not blank
        elif path.suffix == ".svg":
            assert path.read_text().count("<path") >= 10, path.name


def test_static_html_is_self_contained(paper_figures):
    page = (OUTPUT / "figures" / "scene.html").read_text()
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert "MeshCat" in page and "<script src=" not in page  # the viewer is inlined
    assert "127.0.0.1" not in page and "localhost" not in page  # no live server needed


def test_scene_for_a_3d_arm(tmp_path):
    arm = sfcore.Arm.from_example("ur5")
    start = arm.position(arm.q_home)
    plan = sfcore.plan_potential_field(arm, start + np.array([0.1, 0.15, -0.05]), q0=arm.q_home)
    scene = scene_for(arm, plan, target=plan.target, radius=0.008)
    try:
        path = scene.save_html(tmp_path / "ur5.html")
        assert path.stat().st_size > 100_000  # the UR5 meshes are in it
        assert "html" in scene._repr_html_()
    finally:
        scene.close()


def test_scene_needs_a_urdf():
    arm = sfcore.Arm(sfcore.Arm.sr402dd().full_model, axes="xy")
    with pytest.raises(sfcore.SfcoreError, match="URDF"):
        sfcore.viz.ArmScene(arm)


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def screenshot(page: Path, shot: Path, size: tuple[int, int] = (900, 700)) -> np.ndarray:
    """The pixels ``(H, W, 3)`` of a headless Chromium screenshot of an HTML page (``size`` in px)."""
    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have Chromium: .ci/run installs the Debian package 'chromium'")
        pytest.skip("no Chromium on this machine (apt-get install chromium)")
    shot.parent.mkdir(parents=True, exist_ok=True)
    shot.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=10000", f"--screenshot={shot}", page.resolve().as_uri()],
            check=True, capture_output=True, timeout=120,
        )
    pixels = (matplotlib.image.imread(shot)[:, :, :3] * 255).astype(int)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # WebGL drew a scene, not a blank page
    return pixels


def colour_mask(pixels: np.ndarray, name: str, tolerance: int = 40) -> np.ndarray:
    colour = np.array([int(COLORS[name][i:i + 2], 16) for i in (1, 3, 5)])
    return np.abs(pixels - colour).max(axis=2) < tolerance


def test_browser_renders_the_scene(paper_figures):
    pixels = screenshot(OUTPUT / "figures" / "scene.html", OUTPUT / "browser" / "scene.png")

    def near(name, tolerance=40):
        return colour_mask(pixels, name, tolerance)

    assert near("glyph").sum() >= 5, "the singular-vector glyph colour does not appear in the screenshot"
    # the HTML legend overlay: every item's colour swatch in the top-left corner
    corner = (slice(0, 160), slice(0, 360))
    for name in ("path", "glyph", "ball", "loci"):
        assert near(name, 25)[corner].sum() >= 50, f"the legend's {name} swatch is missing"
    # the task is framed: glyphs (along the path) and the ball span at least a third of the width
    task = near("glyph") | near("ball")
    task[corner] = False
    columns = np.flatnonzero(task.any(axis=0))
    assert columns.size and columns.max() - columns.min() >= pixels.shape[1] / 3, columns
    # the path is drawn above the glyphs: its colour shows along the task, outside the legend
    path = near("path", 25)
    path[corner] = False
    assert path.sum() >= 100, "the path is hidden"


def test_predicted_ellipses_have_their_colour_and_a_legend_entry(tmp_path, sr402dd, plan):
    from sfcore.prediction import propagate_covariance

    scene = scene_for(sr402dd, plan, target=plan.target, radius=0.008)
    try:
        scene.add_error_ellipses(plan, propagate_covariance(sr402dd, plan, 25.0).covariance, (0.08, 0.149, 0.3))
        assert scene.legend_entries[-1] == ("predicted error, 2 σ", COLORS["prediction"])
        page = scene.save_html(tmp_path / "prediction.html")
    finally:
        scene.close()
    pixels = screenshot(page, OUTPUT / "browser" / "prediction_scene.png")
    corner = (slice(0, 180), slice(0, 360))
    ellipses = colour_mask(pixels, "prediction", 30)
    assert ellipses[corner].sum() >= 50, "the legend has no swatch of the ellipses' colour"
    ellipses[corner] = False
    assert ellipses.sum() >= 15, "the predicted ellipses are not drawn in their colour"  # thin lines, seen obliquely
    assert not {COLORS["prediction"]} & ({v for k, v in COLORS.items() if k != "prediction"})


def test_sweep_heatmap(tmp_path):
    from sfcore.viz import sweep_heatmaps

    rows = [{"a": a, "b": b, "m.batting_average": (a + b) / 10} for a in (1, 2) for b in (3, 4)]
    (path,) = sweep_heatmaps(rows, ["a", "b"], ["m"], tmp_path)
    assert path.name == "heatmap_m.png"
    image = matplotlib.image.imread(path)[..., :3]
    # four cells of four different batting averages: at least four distinct colours, many pixels each
    colours, counts = np.unique(image.reshape(-1, 3).round(2), axis=0, return_counts=True)
    assert np.sum(counts > 0.01 * counts.sum()) >= 5  # the background and the four cells


def test_a_scene_draws_an_arm_whose_meshes_are_missing(tmp_path, sr402dd):
    import sfcore
    from sfcore.robots import URDF_DIR

    text = (URDF_DIR / "sr402dd.urdf").read_text()
    visual = '<visual><geometry><mesh filename="package://nowhere/link.stl"/></geometry></visual>'
    text = text.replace("</link>", visual + "</link>", 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    arm = sfcore.Arm.from_urdf(path, tip="bat", axes="xy", q_home=sr402dd.q_home)
    line = sfcore.plan_straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.05)
    from sfcore import viz

    with pytest.warns(sfcore.SfcoreWarning, match="drawn without them"):
        scene = viz.scene_for(arm, line)
    try:
        assert "<html" in scene.static_html().lower()
    finally:
        scene.close()


def test_the_error_along_paths_figure_tells_the_aligned_path_from_the_line(sr402dd, plan, section_v):
    """Section V: the planned path's cloud runs along it (5.8 deg on average), the paper's line's
    does not (21.9 deg): the legend's angles say so, one panel for a planar arm."""
    from sfcore.viz.run_figures import fig_error_along_paths

    runs = {"planned": sfcore.monte_carlo(sr402dd, plan, section_v.noise_variance, 300, seed=0),
            "straight_line": sfcore.monte_carlo(sr402dd, section_v.plan("straight_line"), section_v.noise_variance,
                                                300, seed=0)}
    fig = fig_error_along_paths(sr402dd, runs, plan.target, 0.008)
    labels = [text.get_text() for text in fig.legends[0].get_texts()]
    angles = [float(label.split("axis ")[1].split("°")[0]) for label in labels if "axis" in label]
    assert len(fig.axes) == 1 and labels[0].startswith("planned") and angles[0] < 10.0 < angles[1]
    # its title and legend fit in the figure, and the legend stays under the panel (issue 22: the
    # planar arm's panel was a sliver with its title and legend cut off)
    fig.canvas.draw()
    box = fig.bbox
    for artist in (fig._suptitle, fig.legends[0]):
        extent = artist.get_window_extent()
        assert extent.x0 >= box.x0 - 1 and extent.x1 <= box.x1 + 1 and extent.y0 >= box.y0 - 1, artist
        assert extent.y1 <= box.y1 + 1, artist
    assert fig.legends[0].get_window_extent().y1 <= fig.axes[0].get_tightbbox().y0 + 1
    assert fig.axes[0].get_window_extent().height > 0.4 * box.height


class _Misses:
    """Stands for a Monte Carlo run in the comparison figures: its trials' closest approaches."""

    def __init__(self, seed):
        self.misses = np.random.default_rng(seed).gamma(2.0, 0.003, size=400)

    def miss_distance(self, target):
        return self.misses


PAPER_MOTIONS = ("planned", "planned_k_s_zero", "planned_time_matched", "aligned", "aligned_time_matched",
                 "straight_line")


@pytest.mark.parametrize("count", [6, 12, 25])
def test_the_miss_distances_show_every_motion_each_in_its_own_style(count):
    """Issue 32: the figure zipped the motions with four colours, so that make run's six motions
    showed four and the paper's straight line was missing."""
    from sfcore.viz import fig_miss_distances, motion_styles

    names = [*PAPER_MOTIONS, *(f"a_motion_with_a_rather_long_name_{i}" for i in range(count - 6))]
    fig = fig_miss_distances({name: _Misses(i) for i, name in enumerate(names)}, np.zeros(2), 0.008)
    drawn = [p.get_label() for p in fig.axes[0].patches if not p.get_label().startswith("_")]
    assert drawn == names
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert all(n in legend for n in names)
    styles = motion_styles(count)
    assert len({(tuple(np.round(c, 6)), str(s)) for c, s in styles}) == count
    plt.close(fig)


def test_the_batting_average_labels_do_not_overlap():
    from sfcore.batting import HitRate
    from sfcore.viz import fig_batting_averages

    names = [*PAPER_MOTIONS, "windup_own_start", "optimised_time_matched"]
    fig = fig_batting_averages({n: HitRate.from_misses(np.r_[np.zeros(400), np.ones(600)], 0.5) for n in names})
    fig.canvas.draw()
    boxes = [t.get_window_extent() for t in fig.axes[0].get_xticklabels()]
    assert len(boxes) == len(names)
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    plt.close(fig)


@pytest.mark.parametrize("width", [900, 1280, 1600, 2400])
def test_the_scene_has_one_legend_that_fits_at_every_width(paper_figures, width):
    """Issue 32: the page showed the legend twice, the HTML overlay and a white card in the 3-D
    scene, which the frame cut off at 1280-1600 px. The exported page hides the card; the overlay,
    in the top-left corner, shows every swatch at every width."""
    pixels = screenshot(OUTPUT / "figures" / "scene.html", OUTPUT / "browser" / f"scene_{width}.png", (width, 800))
    corner = (slice(0, 160), slice(0, 360))
    for name in ("path", "glyph", "ball", "loci"):
        assert colour_mask(pixels, name, 25)[corner].sum() >= 50, f"the legend's {name} swatch is missing at {width}"
    white = np.all(pixels >= 245, axis=2)
    white[corner] = False
    assert white.sum() < 2000, f"a white card of {white.sum()} px besides the overlay at {width} px"
