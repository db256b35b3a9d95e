"""A plain (non-editable) install ships the bundled robots and scenes as package data."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_loads_irb6600(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT)],
        check=True,
        capture_output=True,
    )
    wheel = next(wheels.glob("dvc_pin-*.whl"))
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
    )
    # Dependencies come from this interpreter's environment, *after* the fresh venv's own
    # site-packages, so the dvc_pin imported is the wheel's and not this checkout.
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    dirs = [d for d in site.getsitepackages() if Path(d).is_dir()]
    (Path(purelib) / "zz_parent_env.pth").write_text(
        "".join(f"import site; site.addsitedir({d!r})\n" for d in dirs)
    )
    script = (
        "import dvc_pin, numpy as np\n"
        "from dvc_pin._resources import data_dir\n"
        "print(dvc_pin.__file__)\n"
        "print(data_dir('robots'))\n"
        "print(data_dir('scenes'))\n"
        "r = dvc_pin.load_robot('irb6600')\n"
        "print(r.fk(np.zeros(6), 'tool0').translation)\n"
        "import importlib.resources as ir, importlib.metadata as md\n"
        "typed = ir.files('dvc_pin').joinpath('py.typed').is_file()\n"
        "print(typed, md.version('dvc_pin') == dvc_pin.__version__)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the wheel, not a checkout
    result = subprocess.run(
        [str(python), "-c", script], capture_output=True, text=True, cwd=tmp_path, check=False,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith(str(env_dir)), lines[0]
    assert "_data" in lines[1] and lines[1].startswith(str(env_dir))
    assert "_data" in lines[2]
    assert "1.662" in lines[3]
    assert lines[4] == "True True"  # py.typed ships; one version source
