"""The viewer in a real browser: headless Chromium screenshots of the live and the saved page.

A meshcat server serves the bin-picking cell (the IRB6600, the bin, the camera frustum
and the target); Chromium renders it with its software WebGL (SwiftShader) and writes a
screenshot; the test counts the pixels of each object's colour. Then the same for the
static page written by ``Viewer.save_html``, opened from disk, and for a notebook's
embedded view (``Viewer.static_cell``) with no server. The UR5's meshes, seen close, are
compared with an independent drawing of the same files (tests/_reference_render.py). The
screenshots are kept in ``out/screenshots/`` (or ``$DVC_PIN_SCREENSHOTS``) for a person
to look at.

Chromium comes from Debian's ``chromium`` package (``.ci/run`` installs it); where it is
missing the tests are skipped with a message saying so.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from dvc_pin.camera import PinholeCamera
from dvc_pin.viz import Viewer

pytestmark = pytest.mark.browser

SHOTS = Path(os.environ.get("DVC_PIN_SCREENSHOTS", Path(__file__).parent.parent / "out" / "screenshots"))
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

# Hue ranges [deg] and minimum saturation of each object's colour, as rendered.
COLOURS = {
    "robot": ((15.0, 35.0), 0.6),  # ABB orange (1.0, 0.43, 0.0)
    "bin": ((205.0, 228.0), 0.4),  # the scene's steel blue (0.25, 0.45, 0.75)
    "frustum": ((44.0, 60.0), 0.2),  # translucent yellow over the floor
    "target": ((285.0, 315.0), 0.5),  # magenta
}


def _chromium() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    pytest.skip(
        "no Chromium found (looked for " + ", ".join(BROWSERS) + "): install Debian's "
        "'chromium' package (apt-get install chromium) to run the browser tests; CI does"
    )


def screenshot(
    url: str, png: Path, tmp_path: Path, size=(1280, 800), budget_ms: int = 8000
) -> np.ndarray:
    """Render ``url`` in headless Chromium and return the screenshot as (H, W, 3) floats."""
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    profile = tmp_path / f"profile-{png.stem}"
    command = [
        _chromium(), "--headless", "--no-sandbox", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-gpu-sandbox",
        f"--user-data-dir={profile}", f"--screenshot={png}",
        f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}", url,
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert png.is_file(), f"Chromium wrote no screenshot (exit {result.returncode}):\n{result.stderr[-3000:]}"
    return np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0


def hsv(image: np.ndarray):
    """Hue [deg], saturation and value of every pixel."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    high, low = image.max(axis=-1), image.min(axis=-1)
    chroma = high - low
    safe = np.where(chroma > 0, chroma, 1.0)
    hue = np.select(
        [high == r, high == g],
        [((g - b) / safe) % 6.0, (b - r) / safe + 2.0],
        (r - g) / safe + 4.0,
    ) * 60.0
    hue = np.where(chroma > 0, hue, -1.0)
    saturation = np.where(high > 0, chroma / np.where(high > 0, high, 1.0), 0.0)
    return hue, saturation, high


def colour_counts(image: np.ndarray) -> dict[str, int]:
    """How many pixels of each object's colour the image has."""
    hue, saturation, value = hsv(image)
    counts = {}
    for name, ((h0, h1), s_min) in COLOURS.items():
        mask = (hue >= h0) & (hue <= h1) & (saturation >= s_min) & (value >= 0.2)
        counts[name] = int(mask.sum())
    return counts


def _bin_picking_viewer() -> Viewer:
    from dvc_pin.scene import load_scene

    scene = load_scene("bin_picking")
    viewer = Viewer(scene.robot, scene, PinholeCamera.paper())
    viewer.show(scene.configurations["start"])
    viewer.show_target(scene.targets["pick"])
    viewer.show_frustum()
    viewer.frame_all()
    return viewer


def _assert_cell_drawn(image: np.ndarray, where: str) -> None:
    counts = colour_counts(image)
    total = image.shape[0] * image.shape[1]
    # big objects: thousands of pixels at 1280 x 800; the target is a 4 cm sphere
    assert counts["robot"] > 0.02 * total, f"{where}: the robot is not drawn ({counts})"
    assert counts["bin"] > 0.005 * total, f"{where}: the bin is not drawn ({counts})"
    assert counts["frustum"] > 0.005 * total, f"{where}: the frustum is not drawn ({counts})"
    assert counts["target"] > 20, f"{where}: the target is not drawn ({counts})"
    # not an empty page: the background alone is grey (unsaturated)
    _, saturation, _ = hsv(image)
    assert (saturation > 0.3).mean() > 0.05, f"{where}: the page looks empty"


@pytest.fixture(scope="module")
def cell():
    viewer = _bin_picking_viewer()
    yield viewer
    viewer.close()


def test_live_page_shows_robot_bin_frustum_and_target(cell, tmp_path):
    image = screenshot(cell.url, SHOTS / "bin_picking_live.png", tmp_path)
    _assert_cell_drawn(image, "live page")


def test_saved_page_opens_from_disk(cell, tmp_path):
    page = cell.save_html(SHOTS / "bin_picking.html")
    image = screenshot(page.resolve().as_uri(), SHOTS / "bin_picking_static.png", tmp_path)
    _assert_cell_drawn(image, "static page (file://)")


def test_embedded_notebook_view_shows_the_cell_without_a_server(tmp_path):
    """The output of ``viewer.static_cell()``, as a saved notebook holds it, in a page on disk.

    The page is the cell's HTML alone (an iframe with ``srcdoc``) and the viewer's
    server is stopped first, so nothing but the output itself can draw the scene.
    """
    viewer = _bin_picking_viewer()
    output = viewer.static_cell(height=760).data
    viewer.close()
    page = tmp_path / "notebook_output.html"
    page.write_text(f"<!DOCTYPE html><html><body style='margin:0'>{output}</body></html>")
    image = screenshot(page.resolve().as_uri(), SHOTS / "bin_picking_notebook_cell.png", tmp_path)
    _assert_cell_drawn(image, "embedded notebook output")


def test_colour_classes_are_not_seen_where_the_objects_are_absent(tmp_path):
    """The control: a robot alone has no bin, frustum or target colour on the page."""
    from dvc_pin import load_robot

    with Viewer(load_robot("irb6600")) as viewer:
        image = screenshot(viewer.url, SHOTS / "robot_alone.png", tmp_path)
    counts = colour_counts(image)
    total = image.shape[0] * image.shape[1]
    assert counts["robot"] > 0.02 * total, counts
    assert counts["bin"] < 1e-4 * total and counts["frustum"] < 1e-4 * total, counts
    assert counts["target"] < 5, counts


def test_a_mesh_robot_is_drawn_whole(tmp_path):
    """The UR5's visual meshes (Collada files) are drawn, in the viewer's steel grey."""
    from dvc_pin import load_robot

    with Viewer(load_robot("ur5")) as viewer:
        viewer.show([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
        viewer.frame_all()
        image = screenshot(viewer.url, SHOTS / "ur5_visual.png", tmp_path)
    steel = (image[..., 2] - image[..., 0]) > 0.04  # bluish grey; the floor and sky are neutral
    assert steel.mean() > 0.01, f"the UR5 covers {steel.mean():.2%} of the page"


UR5_POSE = [0.4, -1.2, 1.7, -2.0, -1.2, 0.6]
# close views of the links whose Collada files have several parts per node
UR5_VIEWS = {
    "wrist": ("wrist_2_link", (0.2, -0.16, 0.12)),
    "base": ("base_link", (0.1, -0.3, 0.15)),
}


@pytest.mark.parametrize("view", sorted(UR5_VIEWS))
def test_ur5_meshes_match_an_independent_rendering(view, tmp_path):
    """The UR5's visual meshes, seen close, as trimesh's OBJ export draws them and where numpy projects them.

    The robot is drawn on black, without the floor, then hidden and the same meshes
    drawn through trimesh's OBJ export and meshcat's OBJ loader (tests/_reference_render.py),
    same lights and colour. Triangles joining vertices of the wrong part (the
    "shattered" base and wrist) change the shading: more than 1 % of the robot's
    pixels then differ from the reference by more than 0.08 (7 % at the base and 9 %
    at the wrist when coal's triangles were drawn, under 0.01 % on a right drawing).
    Both silhouettes must also cover the pixels numpy projects the triangles to
    (IoU >= 0.97), so the reference itself is placed right.
    """
    from _reference_render import draw_obj_reference, projected_silhouette

    from dvc_pin import load_robot
    from dvc_pin.viz.style import MESH_COLOR, hex_color

    robot = load_robot("ur5")
    frame, offset = UR5_VIEWS[view]
    target = robot.fk(np.asarray(UR5_POSE), frame).translation + np.array([0.0, 0.0, 0.05])
    position = target + np.asarray(offset)
    with Viewer(robot) as viewer:
        viewer.show(UR5_POSE)
        viewer.set_visible("floor", False)
        vis = viewer.visualizer
        vis["/Background"].set_property("top_color", [0.0, 0.0, 0.0])
        vis["/Background"].set_property("bottom_color", [0.0, 0.0, 0.0])
        draw_obj_reference(vis, robot, UR5_POSE, hex_color(MESH_COLOR))
        viewer.look_at(target, position)
        vis["reference"].set_property("visible", False)
        drawn_page = viewer.save_html(tmp_path / "drawn.html")
        vis["reference"].set_property("visible", True)
        viewer.set_visible("robot", False)
        reference_page = viewer.save_html(tmp_path / "reference.html")
    drawn = screenshot(drawn_page.resolve().as_uri(), SHOTS / f"ur5_{view}.png", tmp_path)
    reference = screenshot(reference_page.resolve().as_uri(), SHOTS / f"ur5_{view}_reference.png", tmp_path)
    height, width = drawn.shape[:2]
    projected = projected_silhouette(robot, UR5_POSE, target, position, (width, height))
    masks = [image.max(axis=-1) > 0.1 for image in (drawn, reference)] + [projected]
    for mask in masks:
        mask[:24] = False  # meshcat's "Open Controls" bar
    drawn_mask, reference_mask, projected = masks

    def iou(a, b):
        return (a & b).sum() / max((a | b).sum(), 1)

    assert projected.mean() > 0.05, f"the view shows too little of the robot ({projected.mean():.1%})"
    for what, mask in (("reference", reference_mask), ("drawn robot", drawn_mask)):
        assert iou(mask, projected) >= 0.97, f"{what} vs projection: IoU {iou(mask, projected):.3f}"
    both = drawn_mask & reference_mask
    differ = (np.abs(drawn - reference).max(axis=-1) > 0.08)[both].mean()
    assert differ < 0.01, f"{differ:.1%} of the robot's pixels are shaded unlike the reference"


def test_animation_moves_the_arm_and_turns_the_sight_line_red(tmp_path):
    """The saved page plays the path: green sight line on a visible segment, red on a failed one."""
    from dvc_pin import load_robot, paper_experiments

    exp = paper_experiments()[2]  # Experiment 3: the target leaves the view (s ≈ 0.7)
    middle = 0.5 * (exp.q_start + exp.q_end)
    with Viewer(load_robot("irb6600"), camera=PinholeCamera.paper()) as viewer:
        # a 10 cm target draws a 2 cm sight bar: tens of pixels wide in a view framing the
        # whole arm, whatever the arm's pose at the moment of the screenshot
        viewer.show_target(exp.target, radius=0.1)
        viewer.show_frustum(depth=1.5)
        viewer.animate_path([exp.q_start, middle, exp.q_end], visibility=[True, False],
                            seconds_per_segment=3.0)
        viewer.frame_all()
        page = viewer.save_html(SHOTS / "experiment3_path.html").resolve().as_uri()
    first = screenshot(page, SHOTS / "experiment3_path_t1.png", tmp_path, budget_ms=1500)
    second = screenshot(page, SHOTS / "experiment3_path_t4.png", tmp_path, budget_ms=4500)

    def pixels(image, lo, hi):
        hue, saturation, value = hsv(image)
        return int(((hue >= lo) & (hue <= hi) & (saturation > 0.6) & (value > 0.3)).sum())

    green, red = (95.0, 150.0), (0.0, 8.0)
    counts = {name: (pixels(first, *hue), pixels(second, *hue))
              for name, hue in (("green", green), ("red", red))}
    assert counts["green"][0] > 30 and counts["red"][0] < 10, f"first segment: green line ({counts})"
    assert counts["red"][1] > 30 and counts["green"][1] < 10, f"second segment: red line ({counts})"
    assert np.abs(first - second).mean() > 0.002, "the arm did not move"
