"""Two drawings of a robot's visual meshes made without the viewer's mesh code, for the browser test.

- :func:`draw_obj_reference`: every visual mesh file as trimesh reads it whole
  (``force="mesh"``, its own concatenation of the parts), exported to OBJ text by
  trimesh and handed to meshcat's OBJ loader (three.js's ``OBJLoader``), under the
  node ``reference``. Same lights and material as the viewer's robot: a correct
  drawing of the robot matches it pixel for pixel up to rasterisation noise.
- :func:`projected_silhouette`: the pixels the same triangles cover, projected with
  numpy through the browser camera's pinhole model (meshcat's 75° vertical field of
  view, looking from ``position`` at ``target`` with world z up) and filled with PIL,
  no WebGL involved: where the robot must appear on the page.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from PIL import Image, ImageDraw

MESHCAT_FOV_DEG = 75.0


def visual_placements(robot, q):
    """``[(geometry object, (4, 4) T_world_file with the mesh scale)]`` of the visual meshes at ``q``."""
    data = robot.model.createData()
    gmodel = robot.visual_model
    gdata = gmodel.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    pin.updateGeometryPlacements(robot.model, data, gmodel, gdata)
    out = []
    for i, gobj in enumerate(gmodel.geometryObjects):
        if not gobj.meshPath:
            continue
        T = gdata.oMg[i].homogeneous.copy()
        T[:3, :3] = T[:3, :3] @ np.diag(gobj.meshScale)
        out.append((gobj, T))
    return out


def _whole_mesh(path):
    import trimesh

    return trimesh.load(path, force="mesh")


def draw_obj_reference(vis, robot, q, color) -> None:
    """Draw the robot's visual meshes at ``q`` through trimesh's OBJ export (node ``reference``)."""
    import meshcat.geometry as mg
    import trimesh

    material = mg.MeshLambertMaterial(color=color)
    for gobj, T in visual_placements(robot, q):
        text = trimesh.exchange.obj.export_obj(
            _whole_mesh(gobj.meshPath), include_normals=True, include_color=False,
            include_texture=False,
        )
        node = vis["reference"][gobj.name]
        node.set_object(mg.MeshGeometry(text, "obj"), material)
        node.set_transform(T)


def projected_silhouette(robot, q, target, position, size) -> np.ndarray:
    """``(H, W)`` bools: the pixels the robot's visual meshes at ``q`` cover seen from ``position``.

    A world point ``p`` is at ``d = p - position`` from the camera, whose axes are
    forward ``f = (target - position) / |…|``, right ``r = f × z / |…|`` and up
    ``u = r × f``; its normalised device coordinates are
    ``x = (d·r) / ((d·f) tan(fov/2) W/H)`` and ``y = (d·u) / ((d·f) tan(fov/2))``,
    and its pixel ``((x + 1) W / 2, (1 - y) H / 2)``.
    """
    width, height = size
    target, position = np.asarray(target, float), np.asarray(position, float)
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = np.tan(np.radians(MESHCAT_FOV_DEG) / 2)
    canvas = Image.new("L", (width, height), 0)
    draw = ImageDraw.Draw(canvas)
    for gobj, T in visual_placements(robot, q):
        mesh = _whole_mesh(gobj.meshPath)
        d = np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3] - position
        depth = d @ forward
        if np.any(depth < 0.01):
            raise ValueError(f"{gobj.name} reaches behind the camera: choose another view")
        px = (d @ right / (depth * tan_half * width / height) + 1.0) * width / 2
        py = (1.0 - d @ up / (depth * tan_half)) * height / 2
        for a, b, c in mesh.faces:
            draw.polygon([(px[a], py[a]), (px[b], py[b]), (px[c], py[c])], fill=255)
    return np.asarray(canvas) > 0
