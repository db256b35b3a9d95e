"""The exceptions dvc_pin raises.

Every error a user can cause is a :class:`DvcPinError`; the subclasses say which
input was wrong. Messages name the bad value and what would have been accepted.
"""

from __future__ import annotations

from collections.abc import Iterable


class DvcPinError(Exception):
    """Base class of every error dvc_pin raises on bad input or a failed call."""


class UnknownRobotError(DvcPinError, KeyError):
    """A robot name that is neither bundled, in example-robot-data, nor a file."""

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        self.known = tuple(known)
        super().__init__(
            f"unknown robot {name!r}: known robots are {', '.join(self.known)}, "
            "or pass the path of a URDF file"
        )

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnknownFrameError(DvcPinError, KeyError):
    """A frame name the robot model does not have."""

    def __init__(self, name: str, frames: Iterable[str]):
        self.name = name
        self.frames = tuple(frames)
        super().__init__(
            f"unknown frame {name!r}: the model has frames {', '.join(self.frames)}"
        )

    def __str__(self) -> str:
        return str(self.args[0])


class MissingPackageError(DvcPinError, ImportError):
    """An optional package needed for this call is not installed."""

    def __init__(self, package: str, purpose: str):
        self.package = package
        super().__init__(
            f"the package {package!r} is needed {purpose} but is not installed: "
            f"pip install {package}"
        )


class BadUrdfError(DvcPinError, ValueError):
    """A URDF file that cannot be read, is malformed, or describes an unsupported robot."""


class ConfigurationError(DvcPinError, ValueError):
    """A joint configuration of the wrong shape, not finite, or outside the joint limits."""


class BadTargetError(DvcPinError, ValueError):
    """A 3D target that is not a finite 3-vector, or that a check cannot use."""


class BadParameterError(DvcPinError, ValueError):
    """An option or parameter outside its allowed range."""


class SceneError(DvcPinError, ValueError):
    """A scene file that is malformed or names something that does not exist."""


class IKError(DvcPinError, RuntimeError):
    """Inverse kinematics did not reach the requested pose within the tolerances.

    Attributes:
        position_error: the best residual distance reached [m].
        rotation_error: the best residual rotation angle reached [rad].
        attempts: how many initial configurations were tried.
    """

    def __init__(
        self, message: str, *, position_error: float, rotation_error: float, attempts: int
    ):
        self.position_error = float(position_error)
        self.rotation_error = float(rotation_error)
        self.attempts = int(attempts)
        super().__init__(message)


class RoadmapFileError(DvcPinError, ValueError):
    """A saved roadmap that is truncated, corrupt, or built for another robot, scene or setup."""


class GeometryError(DvcPinError, ValueError):
    """A shape or placement that cannot give true distances.

    A negative or zero size, a scaled or mirrored rotation, NaN vertices, a flat mesh used
    as a solid, no geometry at all.
    """


class ModelMismatchError(DvcPinError, RuntimeError):
    """A checker rebuilt elsewhere would not check the caller's model.

    Raised where a pickled checker is unpickled (a pool worker, a copy) when the
    fingerprint of the checker rebuilt from the pickle differs from the one shipped with
    it: the robot, the obstacles or the settings it would check are not the caller's.
    """


class UnknownSceneItemError(SceneError, KeyError):
    """A target, configuration or other named item the scene does not have."""

    def __init__(self, kind: str, name: object, known: Iterable[str], scene: str = ""):
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        where = f"scene {scene!r}" if scene else "the scene"
        super().__init__(
            f"{where} has no {kind} {name!r}; it has {', '.join(map(repr, self.known)) or 'none'}"
        )

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])
