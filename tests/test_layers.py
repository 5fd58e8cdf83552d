"""The package's layers, declared and locked: no module imports a layer above its own.

Layers, lowest first (ARCHITECTURE.md draws the same diagram):

0. base: ``errors``, ``types``, ``_validate``, ``_lazy``, ``geometry``, and the camera records and
   their maths (``camera.model``, ``camera.projection``, ``camera._kernels``), which ``io`` needs;
1. ``io``: frame sources, readers and writers;
2. algorithms: ``imgproc``, ``features``, the rest of ``camera``, ``stereo``, ``slam``, ``robocup``,
   ``landmarks``;
3. ``sim`` and ``hw``: worlds and hardware models built on the algorithms;
4. apps: ``pipeline``, ``bench``, ``cli``.

Every ``import`` and ``from ... import`` counts, at module level or inside a function: a lazy import
is still a dependency. Modules of one layer may import each other. The package root
(``stereoslam/__init__.py``) is the facade over everything and is not checked.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: (module prefix, layer); the longest matching prefix wins
LAYERS: tuple[tuple[str, int], ...] = (
    ("stereoslam.errors", 0), ("stereoslam.types", 0), ("stereoslam._validate", 0), ("stereoslam._lazy", 0),
    ("stereoslam.geometry", 0),
    ("stereoslam.camera.model", 0), ("stereoslam.camera.projection", 0), ("stereoslam.camera._kernels", 0),
    ("stereoslam.io", 1),
    ("stereoslam.imgproc", 2), ("stereoslam.features", 2), ("stereoslam.camera", 2), ("stereoslam.stereo", 2),
    ("stereoslam.slam", 2), ("stereoslam.robocup", 2), ("stereoslam.landmarks", 2),
    ("stereoslam.sim", 3), ("stereoslam.hw", 3),
    ("stereoslam.pipeline", 4), ("stereoslam.bench", 4), ("stereoslam.cli", 4),
    ("stereoslam.batch", 4),
)
LAYER_NAMES = ("base", "io", "algorithms", "sim/hw", "apps")


def layer_of(module: str) -> int | None:
    """The layer of a dotted module name, or None for the package root and foreign modules."""
    best = None
    for prefix, layer in LAYERS:
        if (module == prefix or module.startswith(prefix + ".")) and (best is None or len(prefix) > len(best[0])):
            best = (prefix, layer)
    return None if best is None else best[1]


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, module: str, known: set[str]):
    """``(line, imported module)`` of every import in a file, relative imports resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # ``from stereoslam.camera import _kernels`` imports the submodule, not the package
            subs = [f"{target}.{a.name}" for a in node.names
                    if f"{target}.{a.name}" in known or (target == "stereoslam" and a.name != "*")]
            yield from ((node.lineno, s) for s in subs)
            if len(subs) < len(node.names):
                yield node.lineno, target


def find_violations(src: Path) -> list[str]:
    """Every import in ``src/stereoslam`` of a higher layer than the importing module's."""
    found = []
    paths = sorted((src / "stereoslam").rglob("*.py"))
    known = {_module_name(p, src) for p in paths}
    for path in paths:
        module = _module_name(path, src)
        own = layer_of(module)
        if own is None:
            continue
        for line, target in _imports(path, module, known):
            other = layer_of(target)
            if other is not None and other > own:
                found.append(f"{path.relative_to(src)}:{line}: {module} ({LAYER_NAMES[own]}) imports "
                             f"{target} ({LAYER_NAMES[other]})")
    return found


def test_no_module_imports_a_higher_layer():
    assert find_violations(SRC) == []


def test_every_subpackage_has_a_layer():
    packages = [p.name for p in (SRC / "stereoslam").iterdir() if (p / "__init__.py").exists()]
    modules = [p.stem for p in (SRC / "stereoslam").glob("*.py") if p.stem != "__init__"]
    missing = [n for n in packages + modules if layer_of(f"stereoslam.{n}") is None]
    assert missing == [], f"declare a layer for {missing} in LAYERS and ARCHITECTURE.md"


@pytest.mark.parametrize("planted, expected", [
    ("from stereoslam.pipeline.runner import Pipeline\n", "imports stereoslam.pipeline.runner (apps)"),
    ("def f():\n    from stereoslam.sim import room\n", "imports stereoslam.sim (sim/hw)"),
    ("from ..io import sources\n", "imports stereoslam.io (io)"),
    ("from stereoslam import cli\n", "imports stereoslam.cli (apps)"),
])
def test_a_planted_upward_import_is_found(tmp_path, planted, expected):
    pkg = tmp_path / "stereoslam"
    (pkg / "geometry").mkdir(parents=True)
    for f in (pkg / "__init__.py", pkg / "geometry" / "__init__.py"):
        f.write_text("")
    (pkg / "geometry" / "planted.py").write_text(planted)
    found = find_violations(tmp_path)
    assert len(found) == 1 and expected in found[0], found


def test_imports_within_and_below_a_layer_pass(tmp_path):
    pkg = tmp_path / "stereoslam"
    (pkg / "stereo").mkdir(parents=True)
    for f in (pkg / "__init__.py", pkg / "stereo" / "__init__.py"):
        f.write_text("")
    (pkg / "stereo" / "ok.py").write_text(
        "from stereoslam.features import census\nfrom stereoslam.io.pfm import read_pfm\n"
        "from stereoslam.camera.model import StereoRig\nfrom . import dense\nimport numpy\n")
    assert find_violations(tmp_path) == []
