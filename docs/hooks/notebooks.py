"""MkDocs hook: the research notebooks as pages of the site, with their outputs.

At every build each notebook of ``notebooks/`` is executed in a Jupyter kernel in its
reduced mode (``MAGLEV_JAX_NOTEBOOK_QUICK=1``: fewer modes, speeds and realizations,
the mode the test suite runs) and rendered as a Markdown page: its Markdown cells as
they are, its code cells as Python blocks, its printed output as text blocks, its
figures as PNG files beside the page and Markdown output (a notebook's conclusions
with their numbers) as Markdown. The pages are ``notebooks/<name>.md`` in the site's
navigation.

``MAGLEV_JAX_DOCS_NOTEBOOKS`` chooses what the build does with them:

* ``quick`` (default): execute in the reduced mode;
* ``full``: execute with the full settings (minutes per notebook);
* ``stored``: render them as stored, without outputs (no execution; what the test
  suite's strict build uses, since the suite executes every notebook itself).

A notebook that fails to execute fails the build.
"""

from __future__ import annotations

import base64
import json
import os
import re
from pathlib import Path

MODE_ENV = "MAGLEV_JAX_DOCS_NOTEBOOKS"
MODES = ("quick", "full", "stored")
ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK_DIR = ROOT / "notebooks"


def _text(value) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def _site_links(markdown: str) -> str:
    """Links written for the repository (``../docs/page.md`` from ``notebooks/``) as
    links between the site's pages (the notebook pages live in ``notebooks/`` of the site)."""
    return re.sub(r"\]\(\.\./docs/", "](../", markdown)


def _fence(body: str, lang: str = "") -> str:
    """A fenced block long enough for any backticks inside ``body``."""
    ticks = "```"
    while ticks in body:
        ticks += "`"
    return f"{ticks}{lang}\n{body.rstrip()}\n{ticks}\n"


def notebook_markdown(nb: dict, stem: str, source_link: str | None = None) -> tuple[str, dict[str, bytes]]:
    """A notebook (the nbformat 4 JSON as a dict) as one Markdown page.

    Arguments:
        nb: the notebook, executed or not.
        stem: the page's name; figures are written as ``<stem>_<cell>_<k>.png``.
        source_link: a link to the ``.ipynb`` shown at the top of the page, or ``None``.

    Returns:
        ``(markdown, images)``: the page and its figures ``{file name: PNG bytes}``.
    """
    parts, images = [], {}
    if source_link:
        parts.append(f"[Download the notebook]({source_link}) · executed when the site was built\n")
    for i, cell in enumerate(nb.get("cells", [])):
        src = _text(cell.get("source", ""))
        if cell.get("cell_type") == "markdown":
            parts.append(_site_links(src).rstrip() + "\n")
            continue
        if cell.get("cell_type") != "code" or not src.strip():
            continue
        parts.append(_fence(src, "python"))
        for k, out in enumerate(cell.get("outputs", [])):
            kind = out.get("output_type")
            if kind == "stream":
                parts.append(_fence(_text(out.get("text", "")), "text"))
            elif kind in ("execute_result", "display_data"):
                data = out.get("data", {})
                if "image/png" in data:
                    name = f"{stem}_{i}_{k}.png"
                    images[name] = base64.b64decode(_text(data["image/png"]))
                    parts.append(f"![output of cell {i}]({name})\n")
                elif "text/markdown" in data:
                    parts.append(_site_links(_text(data["text/markdown"])).rstrip() + "\n")
                elif "text/plain" in data:
                    parts.append(_fence(_text(data["text/plain"]), "text"))
            elif kind == "error":
                parts.append(_fence(f"{out.get('ename')}: {out.get('evalue')}", "text"))
    return "\n".join(parts), images


def execute(path: Path, quick: bool = True, timeout: int = 900) -> dict:
    """Run a notebook top to bottom in a Jupyter kernel (in a temporary working
    directory, so that what it writes stays out of the checkout) and return the
    executed notebook as a dict.

    Raises:
        nbclient.exceptions.CellExecutionError: a cell raised (the build fails).
    """
    import tempfile

    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    before = os.environ.get("MAGLEV_JAX_NOTEBOOK_QUICK")
    os.environ["MAGLEV_JAX_NOTEBOOK_QUICK"] = "1" if quick else "0"
    try:
        with tempfile.TemporaryDirectory() as work:
            nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                    resources={"metadata": {"path": work}}).execute()
    finally:
        if before is None:
            os.environ.pop("MAGLEV_JAX_NOTEBOOK_QUICK", None)
        else:
            os.environ["MAGLEV_JAX_NOTEBOOK_QUICK"] = before
    return json.loads(nbformat.writes(nb))


def mode() -> str:
    value = os.environ.get(MODE_ENV, "quick").strip().lower() or "quick"
    if value not in MODES:
        raise ValueError(f"{MODE_ENV} must be one of {', '.join(MODES)}, got {value!r}")
    return value


def on_files(files, config):
    """Add every notebook's page (and figures) to the site's files."""
    from mkdocs.structure.files import File

    how = mode()
    for path in sorted(NOTEBOOK_DIR.glob("*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8")) if how == "stored" else execute(path, quick=how == "quick")
        page, images = notebook_markdown(nb, path.stem, source_link=f"{path.stem}.ipynb")
        files.append(File.generated(config, f"notebooks/{path.stem}.md", content=page))
        files.append(File.generated(config, f"notebooks/{path.stem}.ipynb", abs_src_path=str(path)))
        for name, data in images.items():
            files.append(File.generated(config, f"notebooks/{name}", content=data))
    return files
