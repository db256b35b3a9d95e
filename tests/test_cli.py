"""The ``dvc-pin`` command line (run in-process and as ``python -m dvc_pin``)."""

from __future__ import annotations

import subprocess
import sys

from dvc_pin.cli import main


def test_robots_lists_names(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ("irb6600", "ur5", "ur10", "panda"):
        assert name in out


def test_robots_describes_irb6600(capsys):
    assert main(["robots", "irb6600"]) == 0
    out = capsys.readouterr().out
    assert "joint_6" in out and "tool0" in out
    assert "1.662" in out and "2.055" in out


def test_unknown_robot_is_a_clear_error(capsys):
    assert main(["robots", "nope"]) == 2
    assert "known robots are" in capsys.readouterr().err


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "robots" in capsys.readouterr().out


def test_python_dash_m():
    result = subprocess.run(
        [sys.executable, "-m", "dvc_pin", "robots", "irb6600"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "joint_1" in result.stdout
