"""The README's two commands, and .ci/run running the README's test command."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(text):
    return re.findall(r"```bash\n(.*?)```", text, flags=re.S)


def test_readme_gives_two_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## The two commands", 1)[1].split("\n## ", 1)[0]
    blocks = _bash_blocks(section)
    assert len(blocks) == 2
    main_job, tests = (b.strip() for b in blocks)
    assert "pip install ." in main_job and "dvc-pin" in main_job
    assert 'pip install ".[test]"' in tests and "pytest" in tests


def test_ci_runs_the_readme_test_command():
    text = (ROOT / "README.md").read_text()
    section = text.split("## The two commands", 1)[1].split("\n## ", 1)[0]
    test_command = _bash_blocks(section)[1].strip()
    # The part after the virtual environment is created and activated.
    core = test_command.split("&& ", 2)[-1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert core.replace("pip install", "python -m pip install -q") in ci, core


def test_every_robot_folder_has_a_readme():
    for folder in (ROOT / "robots").iterdir():
        if folder.is_dir():
            assert (folder / "README.md").is_file(), folder
            assert (folder / f"{folder.name}.urdf").is_file(), folder


def test_readme_python_example_runs(capsys):
    text = (ROOT / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "True 25 stays in view"
    assert out[1] == "True"
    assert out[2].startswith("True ")
