"""Shared fixtures: robots are loaded once per test session (loading parses URDF and meshes)."""

from __future__ import annotations

import pytest

import dvc_pin


@pytest.fixture(scope="session")
def irb6600() -> dvc_pin.Robot:
    return dvc_pin.load_robot("irb6600")


@pytest.fixture(scope="session")
def ur5() -> dvc_pin.Robot:
    return dvc_pin.load_robot("ur5")


@pytest.fixture(scope="session")
def panda() -> dvc_pin.Robot:
    return dvc_pin.load_robot("panda")
