"""The viewer's line of sight along a path: red where blocked, the occluder marked.

The meshcat commands of the page (its ``data:`` URLs, msgpack) are decoded and checked;
no browser is needed.
"""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from dvc_pin import PinholeCamera, load_scene
from dvc_pin.cli._occlusion import sight_exclusions
from dvc_pin.errors import BadParameterError
from dvc_pin.visibility import VisibilityChecker
from dvc_pin.viz import Viewer
from dvc_pin.viz.sight import sight_blocked, sight_profile
from dvc_pin.viz.style import OCCLUDER_COLOR, hex_color

umsgpack = pytest.importorskip("umsgpack", reason="meshcat's own dependency")


@pytest.fixture(scope="module")
def case():
    scene = load_scene("bin_picking_divider")
    aware = VisibilityChecker(scene.robot, PinholeCamera.paper(), frame=scene.camera_frame,
                              scene=scene, occlusion=True, sight_excluded_links=sight_exclusions(scene))
    path = np.stack([scene.configurations["occluded_start"], scene.configurations["occluded_goal"]])
    return scene, aware, path


def _commands(viewer: Viewer) -> list[dict]:
    page = viewer.visualizer.static_html()
    encoded = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [umsgpack.unpackb(base64.b64decode(data)) for data in encoded]


def test_sight_blocked_names_the_divider_half_way(case):
    scene, aware, path = case
    qs = path[0] + np.linspace(0.0, 1.0, 41)[:, None] * (path[1] - path[0])
    blocked, names = sight_blocked(aware, qs, scene.targets["pick"])
    assert not blocked[0] and not blocked[-1] and blocked[20]
    assert {n for n in names if n is not None} == {"divider"}
    assert [n is not None for n in names] == blocked.tolist()
    s, d, names2 = sight_profile(aware, path, scene.targets["pick"], samples_per_segment=41)
    np.testing.assert_allclose(s, np.linspace(0.0, 1.0, 41))
    assert names2 == names and ((d <= 0) == blocked).all()


def test_sight_blocked_needs_an_occlusion_aware_checker(case):
    scene, _, path = case
    plain = VisibilityChecker(scene.robot, PinholeCamera.paper(), frame=scene.camera_frame)
    with pytest.raises(BadParameterError, match="occlusion=True"):
        sight_blocked(plain, path, scene.targets["pick"])
    with pytest.raises(BadParameterError, match="2 waypoints"):
        sight_profile(case[1], path[:1], scene.targets["pick"])


def test_the_animation_turns_the_sight_line_red_where_blocked_and_marks_the_divider(case):
    scene, aware, path = case
    P = scene.targets["pick"]
    with Viewer(scene.robot, scene, PinholeCamera.paper()) as viewer:
        viewer.show_target(P)
        viewer.show_frustum()
        frames = viewer.animate_path(path, sight=aware, seconds_per_segment=1.0, fps=20)
        commands = _commands(viewer)
    marks = [c for c in commands if c["type"] == "set_object" and c["path"].startswith("/meshcat/occluders/")]
    assert [c["path"] for c in marks] == ["/meshcat/occluders/divider"]
    materials = marks[0]["object"]["materials"]
    assert materials[0]["color"] == hex_color(OCCLUDER_COLOR)
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {a["path"]: a["clip"]["tracks"] for a in anim["animations"]}
    fail = [t for t in tracks["/meshcat/sight/fail"] if t["name"] == ".visible"][0]
    shown = np.array([k["value"] for k in fail["keys"]], dtype=bool)
    assert len(shown) == frames
    qs = path[0] + np.linspace(0.0, 1.0, frames)[:, None] * (path[1] - path[0])
    expected, _ = sight_blocked(aware, qs, P)
    assert shown.any() and not shown.all()
    assert (shown == expected).all()
