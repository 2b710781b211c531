"""The documentation: the site builds without a warning, the README stays short and
starts with the two set-up commands, and every relative link points to a file."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"

# The two set-up commands a newcomer pastes on a fresh machine; .ci/run runs the second.
INSTALL_AND_RUN = ("python3 -m venv .venv && . .venv/bin/activate && pip install . "
                   "&& maglev-jax reproduce --quick --out results")
INSTALL_AND_TEST = ('python3 -m venv .venv && . .venv/bin/activate && pip install ".[test]" '
                    "&& python -m pytest")
FIRST_SCREEN = 40  # lines
SHELL_LANGUAGES = {"", "bash", "sh", "shell", "console", "zsh"}


def _fenced_blocks(lines):
    """``(first line index, language, body lines)`` of every fenced code block."""
    blocks, i = [], 0
    while i < len(lines):
        m = re.match(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)", lines[i])
        if not m:
            i += 1
            continue
        fence, start, body = m.group(2), i, []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i])
            i += 1
        blocks.append((start, m.group(3).lower(), body))
        i += 1
    return blocks


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # a parent package is missing
        return False


def test_mkdocs_build_strict(tmp_path):
    """``mkdocs build --strict`` passes: no broken link or anchor, no page outside the
    nav, no docstring the API pages cannot render. The notebooks' pages are rendered as
    stored (``MAGLEV_JAX_DOCS_NOTEBOOKS=stored``): this suite executes every notebook
    itself and checks their rendering with outputs (tests/test_notebooks.py)."""
    missing = [m for m in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python") if not _importable(m)]
    assert not missing, f"the docs tools are part of the test extra (pip install '.[test]'); missing: {missing}"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "MAGLEV_JAX_DOCS_NOTEBOOKS": "stored"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, f"mkdocs build --strict failed (rc {proc.returncode}):\n{proc.stderr}"
    assert "WARNING" not in proc.stderr, proc.stderr
    assert (tmp_path / "site" / "index.html").is_file()
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):  # every notebook is a page of the site
        assert (tmp_path / "site" / "notebooks" / nb.stem / "index.html").is_file(), nb.name
        assert (tmp_path / "site" / "notebooks" / nb.name).is_file(), nb.name


def test_readme_is_short():
    size = README.stat().st_size
    assert size <= 10_000, f"README.md is {size} bytes; keep it under 10 000 and move detail into docs/"


def test_readme_first_screen_has_exactly_the_two_setup_commands():
    lines = README.read_text(encoding="utf-8").splitlines()
    blocks = [b for b in _fenced_blocks(lines) if b[0] < FIRST_SCREEN]
    shell = [b for b in blocks if b[1] in SHELL_LANGUAGES]
    commands = [[ln.strip() for ln in body if ln.strip()] for _, _, body in shell]
    assert commands == [[INSTALL_AND_RUN], [INSTALL_AND_TEST]], (
        f"the first {FIRST_SCREEN} lines of README.md must hold exactly two shell blocks, the install-and-run "
        f"command and then the install-and-test command, one line each; found {commands}")
    # no further set-up command hides in another block of the first screen
    others = [ln for start, lang, body in blocks if lang not in SHELL_LANGUAGES for ln in body]
    assert not [ln for ln in others if ln.lstrip().startswith(("python3 -m venv", "pip install"))]
    # CI runs the README's test command
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert INSTALL_AND_TEST in ci


_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def _relative_links(path: Path):
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"(?ms)^(\s*)(`{3,}|~{3,}).*?^\1\2", "", text)  # fenced code
    text = re.sub(r"`[^`\n]*`", "", text)  # inline code
    for target in _LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # URLs, mailto:, anchors on the same page
        yield target.split("#", 1)[0]


def _markdown_files():
    return [README, *sorted(DOCS.rglob("*.md"))]


def _generated_page(path: Path, target: str) -> bool:
    """A link to a notebook's page, which the docs build generates from
    ``notebooks/<name>.ipynb`` (docs/hooks/notebooks.py) as ``docs/notebooks/<name>.md``."""
    page = (path.parent / target).resolve()
    return page.parent == (DOCS / "notebooks").resolve() and page.suffix in (".md", ".ipynb") and \
        (ROOT / "notebooks" / f"{page.stem}.ipynb").is_file()


@pytest.mark.parametrize("path", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_existing_files(path):
    missing = [t for t in _relative_links(path) if not (path.parent / t).exists() and not _generated_page(path, t)]
    assert not missing, f"{path.relative_to(ROOT)} links to missing files: {missing}"
