"""Plots draw on the Axes they are given, return it, and reject what they cannot draw."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from dvc_pin.camera import PinholeCamera  # noqa: E402
from dvc_pin.errors import BadParameterError  # noqa: E402
from dvc_pin.paper import paper_experiments  # noqa: E402
from dvc_pin.plots import (  # noqa: E402
    find_exits,
    plot_bisection_tree,
    plot_clearance,
    plot_image_trajectory,
    plot_sight_clearance,
)
from dvc_pin.visibility import VisibilityChecker  # noqa: E402


@pytest.fixture(scope="module")
def exp3(irb6600):
    chk = VisibilityChecker(irb6600, PinholeCamera.paper())
    e = paper_experiments()[2]
    return chk, e, chk.check(e.q_start, e.q_end, e.target, record=True)


def test_image_trajectory_on_a_given_axes_marks_exits(exp3):
    chk, e, _ = exp3
    traj = chk.image_trajectory(e.q_start, e.q_end, e.target, n=500)
    ax = Figure().add_subplot()
    assert plot_image_trajectory(traj, chk.camera, ax, title="Fig. 7") is ax
    assert ax.get_title() == "Fig. 7"
    exits = find_exits(traj, chk.camera)
    assert exits.shape == (2, 2)  # leaves, then re-enters, at the top border
    assert np.allclose(exits[:, 1], 240.0, atol=1e-6)
    labels = [line.get_label() for line in ax.get_lines()]
    assert "leaves / re-enters" in labels and "target" in labels
    ax2 = Figure().add_subplot()
    plot_image_trajectory(traj, chk.camera, ax2, exits=np.empty((0, 2)))
    assert "leaves / re-enters" not in [line.get_label() for line in ax2.get_lines()]


def test_image_trajectory_with_nan_and_margin(tmp_path):
    cam = PinholeCamera.paper(margin_px=10)
    pts = np.array([[0.0, 0.0], [100.0, 50.0], [np.nan, np.nan], [400.0, 0.0]])
    ax = plot_image_trajectory(pts, cam)  # a new figure
    ax.figure.savefig(tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 0
    import matplotlib.pyplot as plt

    plt.close(ax.figure)
    with pytest.raises(BadParameterError):
        plot_image_trajectory(np.zeros((3, 3)), cam)


def test_clearance_plot(exp3):
    chk, e, _ = exp3
    s = np.linspace(0, 1, 300)
    qs = e.q_start + s[:, None] * (e.q_end - e.q_start)
    d = chk.camera.frustum.clearance(chk.target_in_camera_batch(qs, e.target))
    ax = Figure().add_subplot()
    assert plot_clearance(s, d, ax, tolerance=1e-6) is ax
    assert ax.get_ylabel() == "clearance d [mm]"
    with pytest.raises(BadParameterError):
        plot_clearance(s, d[:-1], ax)


def test_bisection_tree_plot(exp3, irb6600):
    _, e, result = exp3
    ax = Figure().add_subplot()
    assert plot_bisection_tree(result.certificate, ax) is ax
    assert len(ax.collections) == 1
    assert len(ax.collections[0].get_paths()) == len(result.certificate.tree)
    chk = VisibilityChecker(irb6600, PinholeCamera.paper())
    unrecorded = chk.check(e.q_start, e.q_end, e.target).certificate
    with pytest.raises(BadParameterError, match="record=True"):
        plot_bisection_tree(unrecorded, ax)


def test_importing_dvc_pin_does_not_import_pyplot():
    import subprocess
    import sys

    code = "import sys, dvc_pin, dvc_pin.plots; print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_sight_clearance_draws_millimetres_and_names_the_occluder():
    s = np.linspace(0.0, 1.0, 11)
    d = np.where(np.abs(s - 0.5) < 0.15, -0.05, 0.05)  # [m] blocked in the middle
    names = ["divider" if x <= 0 else None for x in d]
    ax = Figure().add_subplot()
    assert plot_sight_clearance(s, d, ax, occluders=names, label="straight", title="t") is ax
    (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == "sight-clearance"]
    np.testing.assert_allclose(line.get_ydata(), 1e3 * d)
    np.testing.assert_allclose(line.get_xdata(), s)
    assert line.get_label() == "straight (blocked by divider)"
    assert len(ax.collections) == 1  # the blocked stretch shaded
    clear = Figure().add_subplot()
    plot_sight_clearance(s, np.full(11, 0.02), clear, label="aware")
    assert [ln.get_label() for ln in clear.get_lines() if ln.get_gid()] == ["aware"]
    assert not clear.collections
    with pytest.raises(BadParameterError):
        plot_sight_clearance(s, d[:5])
