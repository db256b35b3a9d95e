"""The viewer's meshes drawn from their files (dvc_pin/viz/robot.py, reading with dvc_pin.meshes)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def test_animated_mesh_nodes_keep_the_mesh_scale(ur5):
    """A mesh drawn from its file is scaled by its node's transform, in every animation frame too."""
    import copy

    from dvc_pin.viz import Viewer

    robot = copy.deepcopy(ur5)
    gobj = robot.visual_model.geometryObjects[0]
    gobj.meshScale = np.array([2.0, 2.0, 2.0])
    with Viewer(robot) as viewer:
        nodes, _ = next(viewer._robot.poses_along(np.zeros((1, robot.nq)), viewer.camera_frame))
    T = dict(nodes)[viewer._robot.visualizer.getViewerNodeName(gobj, pin.GeometryType.VISUAL)]
    np.testing.assert_allclose(np.linalg.norm(T[:3, :3], axis=0), 2.0, atol=1e-9)
