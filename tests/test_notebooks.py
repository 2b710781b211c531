"""The research notebooks run top to bottom in their reduced mode
(MAGLEV_JAX_NOTEBOOK_QUICK=1), against this checkout's package, and render as the
docs site's pages with their outputs (docs/hooks/notebooks.py).

With nbclient installed (the ``test`` extra) each notebook runs in a Jupyter
kernel and its executed form is rendered as the site renders it: every cell that
shows a figure gives a PNG, every conclusion cell its Markdown; without nbclient,
its code cells run in order as one Python script, which checks the same library
calls."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _hook():
    """The docs build's notebook renderer (docs/hooks/notebooks.py)."""
    spec = importlib.util.spec_from_file_location("docs_notebooks_hook", ROOT / "docs" / "hooks" / "notebooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _env():
    env = dict(os.environ)
    env["MAGLEV_JAX_NOTEBOOK_QUICK"] = "1"
    env["MPLBACKEND"] = "Agg"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def test_notebooks_are_stored_without_outputs():
    assert len(NOTEBOOKS) == 7
    for path in NOTEBOOKS:
        nb = json.loads(path.read_text())
        for cell in nb["cells"]:
            if cell["cell_type"] == "code":
                assert cell.get("outputs") == [] and cell.get("execution_count") is None, path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    if "optimization" in path.stem and importlib.util.find_spec("maglev_jax.studies.optimize") is None:
        pytest.skip("maglev_jax.studies.optimize (suspension optimisation) is not part of this installation yet")
    if importlib.util.find_spec("nbclient") is not None and importlib.util.find_spec("ipykernel") is not None:
        import nbclient
        import nbformat

        for k, v in _env().items():
            if k != "MPLBACKEND":  # the kernel's inline backend: figures become outputs
                monkeypatch.setenv(k, v)
        monkeypatch.delenv("MPLBACKEND", raising=False)
        nb = nbformat.read(path, as_version=4)
        client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                         resources={"metadata": {"path": str(tmp_path)}})
        client.execute()  # raises CellExecutionError naming the cell on any exception
        _check_rendering(json.loads(nbformat.writes(nb)), path.stem)
        return
    nb = json.loads(path.read_text())
    code = "\n\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    code = "\n".join(line for line in code.splitlines() if not line.lstrip().startswith(("%", "!")))
    script = tmp_path / f"{path.stem}.py"
    script.write_text(code + "\n")
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]


def _check_rendering(nb: dict, stem: str):
    """The executed notebook as the docs site renders it: a figure for every cell that
    shows one, the conclusion cells' Markdown, no error output."""
    page, images = _hook().notebook_markdown(nb, stem)
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    shows = [c for c in cells if "plt.show()" in "".join(c["source"])]
    with_png = [c for c in shows if any("image/png" in o.get("data", {}) for o in c.get("outputs", []))]
    assert len(with_png) == len(shows) and len(images) >= len(shows), stem
    assert all(data.startswith(b"\x89PNG") for data in images.values()), stem
    assert all(f"]({name})" in page for name in images), stem
    assert not any(o.get("output_type") == "error" for c in cells for o in c.get("outputs", [])), stem
    md_out = [o for c in cells for o in c.get("outputs", []) if "text/markdown" in o.get("data", {})]
    assert md_out, f"{stem}: no conclusion cell (Markdown output with the run's numbers)"
    for o in md_out:
        assert "".join(o["data"]["text/markdown"]).strip() in page


def test_rendering_of_an_executed_notebook():
    """The renderer keeps Markdown, code, printed text, figures and Markdown output,
    and turns repository links into site links."""
    import base64

    png = b"\x89PNG\r\n\x1a\n" + b"0" * 16
    nb = {"cells": [
        {"cell_type": "markdown", "source": ["# Title\n", "See [the page](../docs/codesign.md)."]},
        {"cell_type": "code", "source": "print(1)", "outputs": [
            {"output_type": "stream", "name": "stdout", "text": ["1.2345\n"]},
            {"output_type": "display_data", "data": {"image/png": base64.b64encode(png).decode()}},
            {"output_type": "display_data", "data": {"text/markdown": "**DAF 1.27** at 150 m/s", "text/plain": "x"}}]},
    ]}
    page, images = _hook().notebook_markdown(nb, "nb")
    assert "# Title" in page and "](../codesign.md)" in page and "```python\nprint(1)\n```" in page
    assert "```text\n1.2345\n```" in page and "**DAF 1.27** at 150 m/s" in page
    assert images == {"nb_1_1.png": png} and "](nb_1_1.png)" in page
