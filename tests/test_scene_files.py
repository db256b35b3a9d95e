"""Scene files that are not plain YAML data, and names a scene does not have.

Each case is refused with a :class:`~dvc_pin.errors.SceneError` naming the file (and the
line, where there is one) and saying what is allowed, before any work is done on it:
sizes, encodings, anchors and aliases (the "billion laughs"), tags, nesting, paths that
are not scene files.
"""

from __future__ import annotations

import os
import pickle
import tracemalloc
from pathlib import Path

import pytest

from dvc_pin import load_scene
from dvc_pin.errors import SceneError, UnknownSceneItemError
from dvc_pin.scene._yaml import MAX_DEPTH, MAX_SCENE_BYTES

GOOD = "robot: irb6600\ntargets:\n  pick: [1.8, 0.1, 0.15]\n"


def _alias_bomb() -> str:
    """Nine levels of nine aliases each: 9⁹ ≈ 387 million strings once expanded."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    previous = "a"
    for name in "bcdefghi":
        lines.append(f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]")
        previous = name
    return "robot: irb6600\nname: *i\n" + "\n".join(lines) + "\n"


def _write(tmp_path: Path, content: str | bytes, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def test_a_good_file_loads(tmp_path):
    scene = load_scene(_write(tmp_path, GOOD))
    assert scene.robot.name == "irb6600" and list(scene.targets) == ["pick"]


def test_an_alias_bomb_is_refused_at_once(tmp_path):
    """The bomb would expand to ~4e8 nodes (PyYAML: tens of seconds and GBs); refused at its first alias."""
    text = _alias_bomb()
    assert len(text.encode()) < 500
    path = _write(tmp_path, text)
    tracemalloc.start()
    try:
        with pytest.raises(SceneError, match=r"scene\.yaml:2: YAML anchors and aliases .* not allowed"):
            load_scene(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20  # bytes: nothing was expanded (expanding it takes GBs)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("robot: &r irb6600\n", r":1: YAML anchors and aliases"),
        ("robot: irb6600\nbase: &b {xyz: [0, 0, 0]}\ncamera: *b\n", r":2: YAML anchors"),
        ("robot: !foo irb6600\n", r":1: the YAML tag '!foo' is not allowed"),
        ("robot: !!python/object:os.system ls\n", r":1: the YAML tag .*python/object"),
        ("robot: !!set {a}\n", r":1: the YAML tag .*set"),
        ("robot: !!binary aGVsbG8=\n", r":1: the YAML tag .*binary"),
        ("robot: irb6600\nname: 2001-01-01\n", r":2: '2001-01-01' reads as a date.*quote it"),
        ("robot: irb6600\nbase: {<<: {xyz: [0, 0, 0]}}\n", r":2: '<<' reads as a merge key"),
        ("robot: irb6600\ntargets: {a: [!!int abc, 0, 0]}\n", r":2: cannot read the value 'abc'"),
        ("robot: irb6600\ntargets: {a: [1" + "0" * 400 + ", 0, 0]}\n",
         r":2: targets\.a\[0\] must be a finite number, got an integer .*beyond float range"),
        ("robot: irb6600\ntargets: {a: [1" + "0" * 5000 + ", 0, 0]}\n", r":2: cannot read the value"),
        ("robot: irb6600\ntargets: {a: [.nan, 0, 0]}\n", r":2: targets\.a\[0\] must be a finite number"),
        ("robot: irb6600\ntargets: " + "[" * 200 + "]" * 200 + "\n",
         rf":2: lists and mappings nested more than {MAX_DEPTH} deep"),
        ("robot: irb6600\x00\n", r": not valid YAML: unacceptable character"),
        ("robot: [irb6600\n", r": not valid YAML"),
        ("", r": the file is empty"),
        ("- 1\n- 2\n", r":1: scene must be a mapping"),
    ],
)
def test_what_is_not_plain_yaml_data_is_refused_with_its_line(tmp_path, text, pattern):
    with pytest.raises(SceneError, match=r"scene\.yaml" + pattern):
        load_scene(_write(tmp_path, text))


def test_a_file_over_1_mib_is_refused_before_it_is_read(tmp_path):
    path = _write(tmp_path, GOOD + "#" * MAX_SCENE_BYTES + "\n")
    with pytest.raises(SceneError, match=r"scene\.yaml: the file is \d+ bytes; scene files are "
                                         r"limited to 1048576 bytes \(1 MiB\)"):
        load_scene(path)
    assert MAX_SCENE_BYTES == 2**20


def test_invalid_utf8_names_the_line(tmp_path):
    path = _write(tmp_path, b"robot: irb6600\nname: \xff\xfe\n")
    with pytest.raises(SceneError, match=r"scene\.yaml:2: the file is not UTF-8 text \(byte 21"):
        load_scene(path)


@pytest.mark.parametrize(
    "value, pattern",
    [
        (None, r"a bundled scene's name or the path of a YAML file, not NoneType"),
        (3, r"not int 3"),
        (b"bin_picking", r"not bytes"),
        ("", r"not a usable scene name or path"),
        ("no_such_scene", r"no scene 'no_such_scene': not a file, and the bundled scenes are "
                          r"bin_picking"),
        ("/no/such/file.yaml", r"no scene '/no/such/file.yaml': not a file"),
        ("x" * 5000, r"no scene|cannot open it"),
    ],
)
def test_what_is_not_a_scene_file_is_refused(value, pattern):
    with pytest.raises(SceneError, match=pattern):
        load_scene(value)


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(SceneError, match=rf"{tmp_path}: is a folder; give the path of a scene's YAML"):
        load_scene(tmp_path)


def test_an_unreadable_file_is_a_scene_error(tmp_path):
    path = _write(tmp_path, GOOD)
    path.chmod(0)
    try:
        if os.access(path, os.R_OK):  # running as root: every file is readable
            pytest.skip("files are readable whatever their mode (root)")
        with pytest.raises(SceneError, match=r"scene\.yaml: cannot read the scene file"):
            load_scene(path)
    finally:
        path.chmod(0o644)


# --------------------------------------------------------------- named items
@pytest.fixture(scope="module")
def bin_scene():
    return load_scene("bin_picking")


def test_a_missing_target_or_configuration_lists_those_there_are(bin_scene):
    with pytest.raises(UnknownSceneItemError, match=r"scene 'bin_picking' has no target 'missing'; "
                                                    r"it has 'pick'"):
        bin_scene.targets["missing"]
    with pytest.raises(SceneError, match=r"has no configuration 'nope'; it has 'home', 'start'"):
        bin_scene.configurations["nope"]
    with pytest.raises(KeyError):  # still a KeyError for code that catches one
        bin_scene.targets["missing"]


def test_named_items_behave_as_dicts(bin_scene):
    targets, configurations = bin_scene.targets, bin_scene.configurations
    assert "pick" in targets and "missing" not in targets
    assert list(targets) == ["pick"] and len(targets) == 1
    assert [k for k, _ in targets.items()] == ["pick"]
    assert targets.get("missing") is None and targets.get("missing", 7) == 7
    assert {k: v.tolist() for k, v in configurations.items()} == {
        k: v.tolist() for k, v in dict(configurations).items()
    }
    copy = pickle.loads(pickle.dumps(targets))
    assert list(copy) == ["pick"]
    with pytest.raises(UnknownSceneItemError, match="has no target 'x'"):
        copy["x"]


def test_a_scene_built_in_code_wraps_its_dicts(bin_scene):
    from dvc_pin.scene import Scene

    scene = Scene("cell", None, bin_scene.robot, (), targets={"a": [0.0, 0.0, 1.0]})
    with pytest.raises(UnknownSceneItemError, match=r"scene 'cell' has no target 'b'; it has 'a'"):
        scene.targets["b"]
    with pytest.raises(UnknownSceneItemError, match=r"has no configuration 'c'; it has none"):
        scene.configurations["c"]
    with pytest.raises(SceneError, match="targets must be a mapping of names, not list"):
        Scene("cell", None, bin_scene.robot, (), targets=[1, 2, 3])  # type: ignore[arg-type]
