"""Every notebook in notebooks/ runs top to bottom, in a kernel of this interpreter.

The kernel is this test's Python (a kernel spec written to a temporary folder, so a
fresh virtual environment needs nothing installed beyond the test extra).
``DVC_PIN_NOTEBOOK_SMALL=1`` asks the notebooks for small roadmaps, and
``DVC_PIN_NOTEBOOK_OUT`` says where they may write files. The stored notebooks carry
no outputs, so none can disagree with the code.
"""

from __future__ import annotations

import base64
import html
import json
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is in the test extra")
nbclient = pytest.importorskip("nbclient", reason="nbclient is in the test extra")

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))
KERNEL = "dvc_pin_tests"


def test_the_four_notebooks_exist():
    names = [p.name for p in NOTEBOOKS]
    assert names == [
        "01_dynamic_visibility.ipynb",
        "02_bin_picking_prm.ipynb",
        "03_your_robot.ipynb",
        "04_occlusion.ipynb",
    ], names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_stored_notebook_has_no_outputs(path):
    stored = json.loads(path.read_text(encoding="utf-8"))  # as stored: nbformat.read fills ids in
    missing = [i for i, cell in enumerate(stored["cells"]) if "id" not in cell]
    assert not missing, f"{path.name} cells {missing} have no id (nbformat 4.5 requires one)"
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, (
                f"{path.name} cell {i} is stored with outputs: clear them "
                "(jupyter nbconvert --clear-output --inplace)"
            )


def test_stored_notebooks_embed_their_views():
    """A displayed view is the embedded page (static_cell), never the live server's iframe."""
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        for i, cell in enumerate(nb.cells):
            if cell.cell_type == "code":
                last = cell.source.strip().splitlines()[-1] if cell.source.strip() else ""
                assert "jupyter_cell(" not in last, f"{path.name} cell {i} shows the live server"


def scene_commands(output_html: str) -> list[dict]:
    """The meshcat commands of the page in an output's ``<iframe srcdoc="...">``, decoded.

    Meshcat's static page replays the scene from ``data:`` URLs of msgpack-encoded
    commands; each is decoded here (no browser needed).
    """
    import umsgpack  # meshcat's own dependency

    match = re.search(r'<iframe srcdoc="([^"]*)"', output_html)
    assert match, f"no iframe with srcdoc in the output: {output_html[:300]!r}"
    page = html.unescape(match.group(1))
    assert "MeshCat.Viewer" in page or "viewer.handle_command_bytearray" in page, page[:300]
    encoded = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [umsgpack.unpackb(base64.b64decode(data)) for data in encoded]


def _views(nb) -> list[str]:
    """The HTML outputs of the executed notebook that hold an iframe."""
    return [
        output.data["text/html"]
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if "text/html" in output.get("data", {}) and "<iframe" in output.data["text/html"]
    ]


def _assert_embedded(view: str, *paths: str) -> None:
    assert "127.0.0.1" not in view and "localhost" not in view, "the view points to a server"
    drawn = {c["path"] for c in scene_commands(view) if c["type"] == "set_object"}
    for prefix in paths:
        assert any(p.startswith(prefix) for p in drawn), f"{prefix} is not in the page ({sorted(drawn)[:20]})"


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A Jupyter data folder with a kernel spec that runs this interpreter."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "dvc_pin tests",
                "language": "python",
            }
        )
    )
    return root


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_dir, tmp_path, monkeypatch):
    pytest.importorskip("ipykernel", reason="ipykernel is in the test extra")
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("DVC_PIN_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("DVC_PIN_NOTEBOOK_OUT", str(tmp_path))
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name=KERNEL,
        timeout=600,
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()  # raises CellExecutionError, with the cell and traceback, on any error
    errors = [
        output
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if output.output_type == "error"
    ]
    assert not errors
    views = _views(nb)
    assert views, f"{path.name} displays no 3D view"
    for view in views:
        _assert_embedded(view, "/meshcat/robot/", "/meshcat/camera/frustum", "/meshcat/target")


def test_a_displayed_view_holds_the_scene(kernel_dir, monkeypatch):
    """``viewer.static_cell()`` as a cell's last expression: the saved output is the scene itself."""
    pytest.importorskip("ipykernel", reason="ipykernel is in the test extra")
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "from dvc_pin import load_robot\n"
        "from dvc_pin.camera import PinholeCamera\n"
        "from dvc_pin.viz import Viewer\n"
        "viewer = Viewer(load_robot('irb6600'), camera=PinholeCamera.paper())\n"
        "viewer.show_target([3.0, 0.0, 1.5])\n"
        "viewer.show_frustum()\n"
        "viewer.static_cell()"
    )]
    nbclient.NotebookClient(nb, kernel_name=KERNEL, timeout=300).execute()
    saved = nbformat.reads(nbformat.writes(nb), as_version=4)  # what a saved notebook holds
    views = _views(saved)
    assert len(views) == 1
    _assert_embedded(views[0], "/meshcat/robot/", "/meshcat/camera/frustum", "/meshcat/target")
