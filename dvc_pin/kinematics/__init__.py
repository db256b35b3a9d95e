"""Robots and their kinematics: loading, configurations, joint axes, chains, IK.

- :mod:`.robot`: :class:`Robot` (Pinocchio model and geometry, checked configurations);
- :mod:`.urdf`: :func:`load_robot` and the registry of known robots;
- :mod:`.axes`: the one place a joint's axis is read from Pinocchio;
- :mod:`.chain`: the joints that move a frame, and batched forward kinematics;
- :mod:`.ik`: :func:`solve_ik`.
"""

from dvc_pin.kinematics.chain import CameraChain, camera_chain
from dvc_pin.kinematics.ik import IKResult, solve_ik
from dvc_pin.kinematics.robot import JointAxes, Robot
from dvc_pin.kinematics.urdf import known_robots, load_robot

__all__ = [
    "CameraChain",
    "IKResult",
    "JointAxes",
    "Robot",
    "camera_chain",
    "known_robots",
    "load_robot",
    "solve_ik",
]
