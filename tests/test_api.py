"""The public API: a small, pinned top level, every name documented, errors under one base."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import dvc_pin

# What a user calls. Changing this list is an API change: update README and the docs.
PUBLIC = (
    "CollisionChecker",
    "CollisionResult",
    "DvcPinError",
    "PathVisibilityResult",
    "PinholeCamera",
    "PlanResult",
    "Roadmap",
    "Robot",
    "Scene",
    "Sphere",
    "VisibilityChecker",
    "VisibilityResult",
    "known_robots",
    "known_scenes",
    "load_robot",
    "load_scene",
    "paper_experiments",
    "solve_ik",
)


def test_the_top_level_exports_exactly_the_pinned_names():
    assert tuple(dvc_pin.__all__) == PUBLIC
    assert list(PUBLIC) == sorted(PUBLIC, key=lambda n: (n[0].islower(), n))


def test_every_exported_name_imports_and_is_documented():
    for name in dvc_pin.__all__:
        obj = getattr(dvc_pin, name)
        doc = inspect.getdoc(obj)
        assert doc and len(doc.split()) >= 4, f"dvc_pin.{name} has no docstring"


def test_every_subpackage_all_imports():
    """Each module's ``__all__`` names exist (mink once exported names that did not)."""
    for info in pkgutil.walk_packages(dvc_pin.__path__, prefix="dvc_pin."):
        if info.name.endswith("__main__"):
            continue  # runs the command line
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            assert hasattr(module, name), f"{info.name}.__all__ lists missing {name!r}"


def test_errors_share_one_base():
    errors = importlib.import_module("dvc_pin.errors")
    for name in dir(errors):
        obj = getattr(errors, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and obj.__module__ == errors.__name__:
            assert issubclass(obj, dvc_pin.DvcPinError), name


def test_one_version():
    from importlib.metadata import version

    assert version("dvc_pin") == dvc_pin.__version__


def test_bundled_robots_are_listed():
    assert dvc_pin.known_robots()[0] == "irb6600"
    assert {"ur5", "ur10", "panda"} <= set(dvc_pin.known_robots())
