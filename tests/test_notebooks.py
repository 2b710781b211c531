"""The research notebooks run top to bottom in their reduced mode
(MAGLEV_JAX_NOTEBOOK_QUICK=1), against this checkout's package.

With nbclient installed (the ``test`` extra) each notebook runs in a Jupyter
kernel; without it, its code cells run in order as one Python script, which
checks the same library calls."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _env():
    env = dict(os.environ)
    env["MAGLEV_JAX_NOTEBOOK_QUICK"] = "1"
    env["MPLBACKEND"] = "Agg"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def test_notebooks_are_stored_without_outputs():
    assert len(NOTEBOOKS) == 6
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
            monkeypatch.setenv(k, v)
        nb = nbformat.read(path, as_version=4)
        client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                         resources={"metadata": {"path": str(tmp_path)}})
        client.execute()  # raises CellExecutionError naming the cell on any exception
        return
    nb = json.loads(path.read_text())
    code = "\n\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    code = "\n".join(line for line in code.splitlines() if not line.lstrip().startswith(("%", "!")))
    script = tmp_path / f"{path.stem}.py"
    script.write_text(code + "\n")
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
