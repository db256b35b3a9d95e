"""Joint axes: the one place the axis of a joint is read from Pinocchio.

dvc_pin supports 1-dof joints only, revolute or prismatic. For both, Pinocchio's motion
subspace ``S`` (a 6-vector, linear part first) is constant in the joint's own frame: a
revolute joint has ``S = (0, z)`` and a prismatic one ``S = (z, 0)`` with ``z`` its unit
axis. Every bound of the package (the camera chain, the travel of robot geometry, the
joint axes of :meth:`~dvc_pin.kinematics.Robot.joint_axes`) reads ``z`` through
:func:`local_axis`, so the sign convention (``q`` increasing turns or slides in the sense
of ``z``) is the same everywhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

__all__ = ["PRISMATIC", "REVOLUTE", "is_prismatic", "is_revolute", "local_axis", "world_axes"]

REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


def is_revolute(joint: Any) -> bool:
    """True for one of Pinocchio's 1-dof revolute joint models."""
    return str(joint.shortname()) in REVOLUTE


def is_prismatic(joint: Any) -> bool:
    """True for one of Pinocchio's 1-dof prismatic joint models."""
    return str(joint.shortname()) in PRISMATIC


def local_axis(model: pin.Model, joint_id: int) -> np.ndarray:
    """The unit axis ``z`` of joint ``joint_id`` in its own frame.

    The angular part of the motion subspace for a revolute joint, the linear part for a
    prismatic one (evaluated at the neutral configuration; for these joints ``S`` does
    not depend on ``q``).
    """
    joint = model.joints[joint_id]
    jdata = joint.createData()
    joint.calc(jdata, pin.neutral(model))
    subspace = np.asarray(jdata.S).reshape(6)
    local = subspace[:3] if is_prismatic(joint) else subspace[3:]
    return np.asarray(local / np.linalg.norm(local), dtype=float)


def world_axes(
    model: pin.Model, data: pin.Data, joint_ids: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Points on and unit directions of the axes of ``joint_ids``, in the world frame.

    ``data`` must hold a forward kinematics (``data.oMi``). The point of each axis is the
    joint frame's origin (on the axis for a revolute joint; any point will do for a
    prismatic one).

    Returns:
        ``(points, directions)``, both ``(len(joint_ids), 3)``.
    """
    ids = [int(j) for j in joint_ids]
    points = np.empty((len(ids), 3))
    directions = np.empty((len(ids), 3))
    for k, j in enumerate(ids):
        oMi = data.oMi[j]
        direction = oMi.rotation @ local_axis(model, j)
        points[k] = oMi.translation
        directions[k] = direction / np.linalg.norm(direction)
    return points, directions
