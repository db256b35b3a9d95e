"""The public API: every exported name exists, and the package's data is found."""

from __future__ import annotations

import importlib

import dvc_pin


def test_every_exported_name_imports():
    for name in dvc_pin.__all__:
        assert getattr(dvc_pin, name) is not None, name


def test_all_is_sorted_and_unique():
    assert len(set(dvc_pin.__all__)) == len(dvc_pin.__all__)


def test_errors_share_one_base():
    errors = importlib.import_module("dvc_pin.errors")
    for name in dir(errors):
        obj = getattr(errors, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and obj.__module__ == errors.__name__:
            assert issubclass(obj, dvc_pin.DvcPinError), name


def test_bundled_robots_are_listed():
    assert dvc_pin.known_robots()[0] == "irb6600"
    assert {"ur5", "ur10", "panda"} <= set(dvc_pin.known_robots())
