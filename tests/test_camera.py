"""PinholeCamera (Eq. 2–3) and its frustum: projection, inward normals, true distances."""

from __future__ import annotations

import numpy as np
import pytest

from dvc_pin.camera import PinholeCamera
from dvc_pin.errors import BadParameterError, BadTargetError


def _distance_to_cone_face(p, u, w):
    """Distance from p to the planar cone {a u + b w : a, b >= 0} (brute force, exact)."""
    best = np.linalg.norm(p)  # the apex
    for ray in (u, w):
        t = max(0.0, p @ ray)
        best = min(best, np.linalg.norm(p - t * ray))
    basis = np.stack([u, w], axis=1)
    coef, *_ = np.linalg.lstsq(basis, p, rcond=None)
    if (coef >= 0).all():
        best = min(best, np.linalg.norm(p - basis @ coef))
    return best


def _random_inside(camera, rng, n, depth=(0.2, 4.0)):
    x0, x1, y0, y1 = camera.image_bounds
    px = rng.uniform(x0, x1, n)
    py = rng.uniform(y0, y1, n)
    z = rng.uniform(*depth, n)
    rays = np.array([camera.ray(a, b) for a, b in zip(px, py, strict=True)])
    return rays * z[:, None], np.stack([px, py], axis=1)


def test_paper_camera_intrinsics():
    cam = PinholeCamera.paper()
    assert cam.focal_px == (500.0, 500.0)
    assert cam.image_bounds == (-320.0, 320.0, -240.0, 240.0)
    assert "pixels per millimetre" in PinholeCamera.paper.__doc__


def test_projection_of_known_points():
    cam = PinholeCamera.paper()
    # Experiment 2 at q = 0: the target (3, 0, 1.2) seen from tool0 at (1.662, 0, 2.055).
    x_i, y_i = cam.project([0.855, 0.0, 1.338])
    assert x_i == pytest.approx(-319.506, abs=1e-3)
    assert y_i == 0.0
    assert np.allclose(cam.project([0.0, 0.0, 2.0]), [0.0, 0.0])
    # The paper's sign: +X in the camera frame lands at negative x_i.
    assert cam.project([0.1, 0.2, 1.0]) == pytest.approx([-50.0, -100.0])
    other = PinholeCamera(4.0, pixels_per_mm=(200.0, 150.0), principal_point=(10.0, -5.0),
                          x_range=(-300, 400), y_range=(-200, 200))
    assert other.project([0.1, 0.2, 2.0]) == pytest.approx([-800 * 0.05 + 10, -600 * 0.1 - 5])
    batch = other.project(np.array([[0.1, 0.2, 2.0], [0.0, 0.0, -1.0]]))
    assert batch.shape == (2, 2) and np.isnan(batch[1]).all()
    # ray() inverts project()
    assert other.project(other.ray(37.0, -12.0)) == pytest.approx([37.0, -12.0])


def test_normals_are_unit_inward_and_contain_the_corner_rays():
    for cam in (PinholeCamera.paper(),
                PinholeCamera(8.0, pixels_per_mm=(50, 70), principal_point=(100, 40),
                              x_range=(-50, 600), y_range=(-20, 300))):
        fr = cam.frustum
        assert fr.normals.shape == (4, 3)
        assert np.allclose(np.linalg.norm(fr.normals, axis=1), 1.0)
        x0, x1, y0, y1 = cam.image_bounds
        centre = cam.ray(0.5 * (x0 + x1), 0.5 * (y0 + y1))
        assert (fr.normals @ centre > 0).all()
        corners = cam.corner_directions()
        for k in range(4):
            assert abs(fr.normals[k] @ corners[k]) < 1e-12
            assert abs(fr.normals[k] @ corners[(k + 1) % 4]) < 1e-12
    # the optical axis is inside the paper camera
    assert PinholeCamera.paper().frustum.clearance([0, 0, 1.0]) > 0


def test_clearance_is_the_true_distance_to_the_boundary_inside():
    cam = PinholeCamera(5.0, principal_point=(30.0, -20.0), x_range=(-320, 300),
                        y_range=(-260, 240))
    rng = np.random.default_rng(1)
    points, _ = _random_inside(cam, rng, 200)
    corners = cam.corner_directions()
    for p in points:
        brute = min(_distance_to_cone_face(p, corners[k], corners[(k + 1) % 4]) for k in range(4))
        assert cam.frustum.clearance(p) == pytest.approx(brute, rel=1e-9, abs=1e-12)


def test_inside_iff_the_image_is_inside_and_behind_is_outside():
    cam = PinholeCamera.paper()
    rng = np.random.default_rng(2)
    p = rng.normal(size=(2000, 3)) * [1.0, 1.0, 1.5]
    img = cam.project(p)
    x0, x1, y0, y1 = cam.image_bounds
    in_image = (p[:, 2] > 0) & (img[:, 0] > x0) & (img[:, 0] < x1) & (img[:, 1] > y0) & (img[:, 1] < y1)
    d = cam.frustum.clearance(p)
    assert np.array_equal(d > 0, in_image)
    assert (d[p[:, 2] <= 0] <= 0).all()
    assert cam.frustum.clearance([0.0, 0.0, -1.0]) < 0
    assert cam.frustum.clearance([0.0, 0.0, 0.0]) == 0.0


def test_margin_shrinks_the_image():
    plain = PinholeCamera.paper()
    margin = PinholeCamera.paper(margin_px=5.0)
    assert margin.image_bounds == (-315.0, 315.0, -235.0, 235.0)
    p = plain.ray(318.0, 0.0) * 2.0
    assert plain.frustum.clearance(p) > 0
    assert margin.frustum.clearance(p) < 0
    q = plain.ray(310.0, 230.0)
    assert margin.frustum.clearance(q) > 0
    assert margin.frustum.clearance(q) < plain.frustum.clearance(q)


def test_near_and_far_planes():
    cam = PinholeCamera.paper(near=0.5, far=2.0)
    fr = cam.frustum
    assert fr.normals.shape == (6, 3) and len(fr.names) == 6
    assert fr.clearance([0, 0, 0.4]) == pytest.approx(-0.1)
    assert fr.clearance([0, 0, 2.5]) == pytest.approx(-0.5)
    assert fr.clearance([0, 0, 0.6]) == pytest.approx(0.1)
    assert fr.clearance([0, 0, 1.95]) == pytest.approx(0.05)
    # d stays a true distance: the ball of radius d is inside, a step past the nearest
    # face by a little more is outside.
    rng = np.random.default_rng(3)
    points, _ = _random_inside(cam, rng, 300, depth=(0.5, 2.0))
    for p in points:
        d = fr.clearance(p)
        dirs = rng.normal(size=(64, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        assert (fr.clearance(p + 0.999999 * d * dirs) > -1e-12).all()
        k = int(np.argmin(fr.face_distances(p)))
        assert fr.clearance(p - 1.000001 * d * fr.normals[k]) < 0


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(focal_length_mm=0.0),
        dict(focal_length_mm=-5.0),
        dict(focal_length_mm=float("nan")),
        dict(focal_length_mm=5.0, pixels_per_mm=(0.0, 100.0)),
        dict(focal_length_mm=5.0, pixels_per_mm=(100.0,)),
        dict(focal_length_mm=5.0, x_range=(10.0, 10.0)),
        dict(focal_length_mm=5.0, y_range=(5.0, -5.0)),
        dict(focal_length_mm=5.0, margin_px=-1.0),
        dict(focal_length_mm=5.0, margin_px=400.0),
        dict(focal_length_mm=5.0, near=0.0),
        dict(focal_length_mm=5.0, near=2.0, far=1.0),
        dict(focal_length_mm=5.0, principal_point=(float("inf"), 0.0)),
    ],
)
def test_bad_intrinsics_are_rejected(kwargs):
    with pytest.raises(BadParameterError):
        PinholeCamera(**kwargs)


def test_bad_points_are_rejected():
    cam = PinholeCamera.paper()
    with pytest.raises(BadTargetError):
        cam.project([1.0, 2.0])
    with pytest.raises(BadTargetError):
        cam.frustum.clearance(np.zeros((2, 2, 3)))


def test_camera_is_frozen_and_hashable():
    cam = PinholeCamera.paper()
    with pytest.raises(AttributeError):
        cam.focal_length_mm = 4.0
    assert cam == PinholeCamera.paper()
    assert hash(cam) == hash(PinholeCamera.paper())
