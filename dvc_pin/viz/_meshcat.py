"""Meshcat, imported on first use (planning and checking never load it)."""

from __future__ import annotations

import warnings
from types import ModuleType
from typing import Any

import numpy as np

from dvc_pin.errors import MissingPackageError

__all__ = ["meshcat_modules", "translucent_points_material", "z_cylinder"]


def meshcat_modules() -> tuple[ModuleType, ModuleType]:
    """``meshcat`` and ``meshcat.geometry``.

    Raises:
        MissingPackageError: meshcat is not installed.
    """
    try:
        with warnings.catch_warnings():  # meshcat's server module imports a deprecated zmq API
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.geometry as mg
    except ImportError:  # pragma: no cover - a declared dependency
        raise MissingPackageError("meshcat", "to show the robot in a browser") from None
    return meshcat, mg


def z_cylinder(length: float, radius: float) -> Any:
    """A meshcat cylinder along z (meshcat's own is along y, as in three.js)."""
    _, mg = meshcat_modules()
    to_z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    cls = type("ZCylinder", (mg.Cylinder,), {"intrinsic_transform": lambda self: to_z})
    return cls(length, radius)


def translucent_points_material(size: float, opacity: float) -> Any:
    """A three.js ``PointsMaterial`` of ``size`` metres and ``opacity`` in (0, 1].

    Meshcat's own ``PointsMaterial`` is always opaque. Translucent points write no
    depth, so they never hide each other or what lies behind them.
    """
    _, mg = meshcat_modules()
    base = mg.PointsMaterial

    def lower(self: Any, object_data: Any) -> dict[str, Any]:
        data: dict[str, Any] = base.lower(self, object_data)
        data.update(transparent=opacity < 1.0, opacity=float(opacity), depthWrite=opacity >= 1.0)
        return data

    cls = type("TranslucentPointsMaterial", (base,), {"lower": lower})
    return cls(size=float(size))
