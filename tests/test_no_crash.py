"""Degenerate geometry gives a typed error, never a crash of the interpreter.

Each case runs in a child interpreter (a segfault there cannot take the test run down):
it must exit normally, having caught a :class:`~dvc_pin.errors.DvcPinError` whose
message says what was wrong. Before these checks, a flat mesh used as a convex hull
killed the interpreter (signal 11) inside coal's qhull, in ``load_scene``, in
``CollisionChecker`` and in ``dvc-pin check-collision``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FLAT_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"
# a 1 m square 10 nm thick: spans 3D in exact arithmetic, crashes coal's qhull
SLAB_OBJ = "".join(f"v {x} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1e-8)) + (
    "f 1 2 4\nf 1 4 3\nf 5 8 6\nf 5 7 8\nf 1 5 6\nf 1 6 2\nf 3 4 8\nf 3 8 7\nf 1 3 7\nf 1 7 5\n"
    "f 2 6 8\nf 2 8 4\n"
)
NAN_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"

CATCH = """
from dvc_pin.errors import DvcPinError
try:
{body}
except DvcPinError as exc:
    print("TYPED", type(exc).__name__, exc)
else:
    print("NO ERROR")
"""

# a robot with a flat mesh as a link's collision geometry, edited in code
FLAT_LINK = """
    import coal, numpy as np, pinocchio as pin
    from dvc_pin import CollisionChecker, load_robot
    robot = load_robot("irb6600")
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(2, 4); mesh.addVertices(v); mesh.addTriangles(np.array([[0, 1, 2], [1, 3, 2]]))
    mesh.endModel()
    robot.collision_model.addGeometryObject(pin.GeometryObject("plate", 6, 0, pin.SE3.Identity(), mesh))
    CollisionChecker(robot)  # meshes (the default): a surface is fine, and nothing crashes
    CollisionChecker(robot, geometry="hull")  # its hull: refused before qhull sees it
"""


def _scene(tmp_path: Path, obj: str) -> Path:
    (tmp_path / "part.obj").write_text(obj)
    path = tmp_path / "scene.yaml"
    path.write_text("robot: irb6600\nobstacles:\n  - {name: part, mesh: {file: part.obj}}\n")
    return path


def _run(args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, timeout=300,
                          cwd=ROOT)


def _python(body: str) -> subprocess.CompletedProcess:
    indented = "\n".join("    " + line.strip() for line in body.strip().splitlines())
    return _run(["-c", CATCH.format(body=indented)])


@pytest.mark.parametrize(
    ("obj", "message"),
    [(FLAT_OBJ, "lie on one plane"), (SLAB_OBJ, "lie on one plane"), (NAN_OBJ, "not finite")],
    ids=["flat", "thin-slab", "nan-vertex"],
)
@pytest.mark.parametrize("entry", ["load_scene", "checker", "cli"])
def test_degenerate_meshes_give_typed_errors(tmp_path, obj, message, entry):
    path = _scene(tmp_path, obj)
    if entry == "cli":
        proc = _run(["-m", "dvc_pin", "check-collision", str(path), "0,0,0,0,0,0", "0,0,0,0,0,0.1"])
        assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
        assert "SceneError" in proc.stderr or message in proc.stderr, proc.stderr[-2000:]
        assert message in proc.stderr
        return
    body = f"from dvc_pin import load_scene, CollisionChecker\nscene = load_scene({str(path)!r})\n"
    if entry == "checker":
        body += "CollisionChecker(scene.robot, scene)\n"
    proc = _python(body)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "TYPED SceneError" in proc.stdout and "obstacle 'part'" in proc.stdout, proc.stdout
    assert message in proc.stdout


def test_a_flat_link_mesh_gives_a_typed_error():
    proc = _python(FLAT_LINK)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "TYPED GeometryError" in proc.stdout and "'plate'" in proc.stdout, proc.stdout


@pytest.mark.parametrize(
    ("geometry", "placement", "message"),
    [
        ("None", "pin.SE3.Identity()", "has no geometry"),
        ("coal.Box(-1, 1, 1)", "pin.SE3.Identity()", "must be positive"),
        ("coal.Box(1, 1, 1)", "pin.SE3(100 * np.eye(3), np.zeros(3))", "not a rotation"),
    ],
    ids=["none", "negative-box", "scaled-pose"],
)
def test_bad_obstacles_in_code_give_typed_errors(geometry, placement, message):
    proc = _python(f"""
        import coal, numpy as np, pinocchio as pin
        from dvc_pin.scene import Obstacle
        Obstacle("crate", "box", {{}}, {placement}, {geometry})
    """)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "TYPED GeometryError" in proc.stdout and message in proc.stdout, proc.stdout
