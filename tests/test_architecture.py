"""The package's structure, measured with ``ast`` (docs/architecture.md):

* no import cycle between the package's modules (function-level imports count);
* no module imports the package root (``maglev_jax/__init__.py`` only re-exports);
* imports run one way through the layers
  model → outputs → solvers → io → studies → paper / validation → cli
  (``_checks``, ``_eval`` and ``_version`` are leaves anyone may import);
* no function over 120 lines, no module over 600 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "maglev_jax"

LAYERS = {"_checks": 0, "_eval": 0, "_version": 0, "model": 1, "outputs": 2, "solvers": 3, "io": 4, "studies": 5,
          "paper": 6, "validation": 6, "cli": 7}
MAX_FUNCTION_LINES = 120
MAX_MODULE_LINES = 600
EXCEPTIONS: dict[str, str] = {}  # "module:function" -> reason (docs/architecture.md lists any)


def _modules():
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


MODULES = _modules()


def _resolve(name: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    if node.level:
        base = base[: len(base) - (node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))
    return node.module or ""


def _imports(name: str):
    """``(target module, lineno)`` of every import of a package module by ``name``."""
    path, is_pkg = MODULES[name]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "maglev_jax" or a.name.startswith("maglev_jax."):
                    yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(name, is_pkg, node)
            if target != "maglev_jax" and not target.startswith("maglev_jax."):
                continue
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in MODULES]
            if subs:  # ``from . import reference``: the submodules themselves
                yield from ((s, node.lineno) for s in subs)
                if len(subs) == len(node.names):
                    continue
            yield target, node.lineno


def _layer(name: str) -> int:
    return LAYERS[name.split(".")[1]]


def test_every_module_has_a_layer():
    missing = sorted({n.split(".")[1] for n in MODULES if n != "maglev_jax" and n.split(".")[1] not in LAYERS})
    assert not missing, f"top-level modules/packages without a layer: {missing}"


def test_no_module_imports_the_package_root():
    bad = [f"{n}:{line}" for n in MODULES if n != "maglev_jax" for t, line in _imports(n) if t == "maglev_jax"]
    assert not bad, f"modules importing the package root: {bad}"


def test_imports_run_one_way_through_the_layers():
    bad = []
    for n in MODULES:
        if n == "maglev_jax":
            continue
        for t, line in _imports(n):
            if t in MODULES and t != "maglev_jax" and _layer(t) > _layer(n):
                bad.append(f"{n}:{line} imports {t}")
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


def test_no_import_cycle():
    graph = {n: sorted({t for t, _ in _imports(n) if t in MODULES and t != n}) for n in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for t in graph[n]:
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def _function_sizes():
    for name, (path, _) in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield f"{name}:{node.name}", node.end_lineno - node.lineno + 1


def test_no_function_over_120_lines():
    long = [f"{k} ({n} lines)" for k, n in _function_sizes() if n > MAX_FUNCTION_LINES and k not in EXCEPTIONS]
    assert not long, "functions over 120 lines: " + ", ".join(long)


def test_no_module_over_600_lines():
    long = [f"{n} ({len(p.read_text().splitlines())} lines)" for n, (p, _) in MODULES.items()
            if len(p.read_text().splitlines()) > MAX_MODULE_LINES and n not in EXCEPTIONS]
    assert not long, "modules over 600 lines: " + ", ".join(long)


@pytest.mark.parametrize("fake", ["cycle", "root", "layer"])
def test_the_checks_see_a_violation(fake, monkeypatch, tmp_path):
    """The measurements above are not vacuous: a planted cycle, root import and
    upward import are each reported."""
    planted = {"cycle": {"planted": "from .planted_b import x\n", "planted_b": "from .planted import y\n"},
               "root": {"planted": "from .. import __version__\n"},
               "layer": {"planted": "from ..studies.sweep import speed_sweep\n"}}[fake]
    for stem, text in planted.items():
        path = tmp_path / f"{stem}.py"
        path.write_text(text)
        monkeypatch.setitem(MODULES, f"maglev_jax.model.{stem}", (path, False))
    check = {"cycle": test_no_import_cycle, "root": test_no_module_imports_the_package_root,
             "layer": test_imports_run_one_way_through_the_layers}[fake]
    with pytest.raises(AssertionError, match="maglev_jax.model.planted"):
        check()
