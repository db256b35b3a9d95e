"""The robot in meshcat: Pinocchio's ``MeshcatVisualizer`` with whole meshes and our colours.

:class:`RobotDrawing` loads the robot's visual or collision geometry under the node
``robot/``, puts it at a configuration, and answers the kinematic questions the other
drawings ask (where a frame is, where the geometry is along an animation).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.kinematics import Robot
from dvc_pin.meshes import mesh_parts
from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.style import COLLISION_COLOR, MESH_COLOR, PIN_DEFAULT_MESH_COLOR, hex_color

__all__ = ["GEOMETRIES", "RobotDrawing"]

GEOMETRIES = ("visual", "collision")


class RobotDrawing:
    """A robot drawn in a meshcat visualiser, with its own Pinocchio data.

    Args:
        vis: the ``meshcat.Visualizer`` to draw in.
        robot: the robot.
        geometry: ``"visual"`` or ``"collision"``: which of its geometries is shown.
    """

    def __init__(self, vis: Any, robot: Robot, geometry: str):
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.geometry = geometry
        self.model = robot.model
        self.data = robot.model.createData()
        self.vis = vis
        self.visualizer = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
        self.visualizer.initViewer(viewer=vis, open=False)
        self.visualizer.loadViewerModel(
            rootNodeName="robot",
            collision_color=list(COLLISION_COLOR) if geometry == "collision" else None,
        )
        self._replace_mesh_files()
        self.visualizer.displayCollisions(geometry == "collision")
        self.visualizer.displayVisuals(geometry == "visual")

    def _replace_mesh_files(self) -> None:
        """Draw mesh-file geometry whole, in one colour per link.

        Meshcat's Collada (.dae) loader, which Pinocchio uses, drops the parts of
        multi-material files (the UR arms' joint housings, for one) and ignores a
        colour given for them.

        - Visual meshes: each part is read from the file by trimesh
          (:mod:`dvc_pin.meshes`) and drawn as its own triangle mesh, a child
          ``part<i>`` of the geometry's node, whose transform (Pinocchio's, with the
          mesh scale) places the file's frame. Not coal's triangles: in such files
          they join vertices of the wrong part (the UR5's "shattered" base and wrist).
        - Collision meshes: the triangles of the robot's collision model, which are
          what the collision check uses (coal's, or the file's as trimesh reads them
          where coal's were wrong: :func:`dvc_pin.meshes.checked_mesh`), so the
          picture shows what is checked. With a mesh scale other
          than 1 Pinocchio's drawing stays (coal's triangles are scaled already, the
          node's transform would scale them twice).
        """
        import coal
        from pinocchio.visualize.meshcat_visualizer import loadMesh

        _, mg = meshcat_modules()
        viz = self.visualizer
        models = (
            (viz.visual_model, pin.GeometryType.VISUAL, None),
            (viz.collision_model, pin.GeometryType.COLLISION, COLLISION_COLOR),
        )
        for gmodel, gtype, override in models:
            for gobj in gmodel.geometryObjects:
                if not isinstance(gobj.geometry, coal.BVHModelBase):
                    continue
                from_file = gtype == pin.GeometryType.VISUAL and bool(gobj.meshPath)
                if not from_file and not np.allclose(gobj.meshScale, 1.0):
                    continue
                color = np.asarray(override if override is not None else gobj.meshColor)
                if override is None and np.allclose(color, PIN_DEFAULT_MESH_COLOR):
                    color = np.asarray(MESH_COLOR)
                material = mg.MeshLambertMaterial(
                    color=hex_color(color), opacity=float(color[3]), transparent=float(color[3]) < 1.0
                )
                node = self.vis[viz.getViewerNodeName(gobj, gtype)]
                if not from_file:
                    node.set_object(loadMesh(gobj.geometry), material)
                    continue
                node.delete()  # Pinocchio's object; the node's transform is set by display()
                for i, (vertices, faces) in enumerate(mesh_parts(gobj.meshPath)):
                    node[f"part{i}"].set_object(mg.TriangularMeshGeometry(vertices, faces), material)

    def load_primitive(self, geometry_object: Any) -> Any:
        """Pinocchio's meshcat shape for a coal primitive (None when it has none)."""
        return self.visualizer.loadPrimitive(geometry_object)

    def neutral(self) -> np.ndarray:
        """The configuration of zeros, clipped to the joint limits."""
        return np.clip(np.zeros(self.robot.nq), self.robot.lower, self.robot.upper)

    def display(self, q: np.ndarray) -> None:
        """Put the drawn robot at ``q``."""
        self.visualizer.display(q)

    def frame_pose(self, q: np.ndarray, frame: str) -> pin.SE3:
        """``T_world_frame`` at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.model.getFrameId(frame)])

    def frame_origins(self, q: np.ndarray) -> np.ndarray:
        """``(n_frames, 3)`` origins of every frame of the model at ``q`` (world) [m]."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([f.translation for f in self.data.oMf])

    def frame_positions(self, configurations: np.ndarray, frame: str) -> np.ndarray:
        """``(N, 3)`` positions of ``frame`` at each of ``(N, nq)`` configurations (world) [m]."""
        frame_id = self.model.getFrameId(frame)
        out = np.empty((len(configurations), 3))
        for i, q in enumerate(configurations):
            pin.framesForwardKinematics(self.model, self.data, q)
            out[i] = self.data.oMf[frame_id].translation
        return out

    def poses_along(
        self, configurations: np.ndarray, frame: str
    ) -> Iterator[tuple[list[tuple[str, np.ndarray]], pin.SE3]]:
        """For each configuration, the shown geometry's nodes and poses, and ``T_world_frame``.

        Yields:
            ``(nodes, T_world_frame)``: ``nodes`` lists ``(meshcat path, (4, 4) pose)``
            of every object of the shown geometry.
        """
        viz, model, data = self.visualizer, self.model, self.data
        if self.geometry == "visual":
            gmodel, gdata, gtype = viz.visual_model, viz.visual_data, pin.GeometryType.VISUAL
        else:
            gmodel, gdata, gtype = viz.collision_model, viz.collision_data, pin.GeometryType.COLLISION
        names = [viz.getViewerNodeName(g, gtype) for g in gmodel.geometryObjects]
        # the node's transform carries the mesh scale, as Pinocchio's display() sets it
        scales = [np.diag([*np.asarray(g.meshScale, dtype=float), 1.0]) for g in gmodel.geometryObjects]
        frame_id = model.getFrameId(frame)
        for q in configurations:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            nodes = [(name, gdata.oMg[i].homogeneous @ scales[i]) for i, name in enumerate(names)]
            yield nodes, data.oMf[frame_id]
