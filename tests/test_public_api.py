"""The public faces: every package re-exports its names lazily, and every name resolves.

``import stereoslam as ss; ss.stereo.compute_disparity`` must work and tab-complete, and a name
listed in a package's ``__all__`` must be importable from it (a typo in a lazy table would
otherwise surface only when a user first touches the name).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import stereoslam

PACKAGES = sorted(
    m.name for m in pkgutil.walk_packages(stereoslam.__path__, "stereoslam.") if m.ispkg
)


def test_the_root_exposes_every_subpackage():
    top = {n.split(".")[1] for n in PACKAGES}
    assert top <= set(dir(stereoslam)), top - set(dir(stereoslam))
    assert callable(stereoslam.stereo.compute_disparity)
    assert isinstance(stereoslam.__version__, str)


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_resolves(name):
    pkg = importlib.import_module(name)
    assert hasattr(pkg, "__all__"), f"{name} has no __all__"
    assert sorted(dir(pkg)) == sorted(pkg.__all__) or set(pkg.__all__) <= set(dir(pkg))
    for attr in pkg.__all__:
        assert getattr(pkg, attr) is not None, f"{name}.{attr}"


#: Packages whose face is one :func:`stereoslam._lazy.attach` table: ``dir()`` is exactly ``__all__``.
ATTACHED = ("stereoslam.stereo", "stereoslam.features", "stereoslam.imgproc", "stereoslam.pipeline",
            "stereoslam.bench", "stereoslam.cli")


@pytest.mark.parametrize("name", ATTACHED)
def test_attached_faces_list_exactly_what_they_export(name):
    pkg = importlib.import_module(name)
    assert pkg.__all__ and sorted(dir(pkg)) == sorted(pkg.__all__)


@pytest.mark.parametrize("name", PACKAGES)
def test_an_unknown_name_is_an_attribute_error(name):
    pkg = importlib.import_module(name)
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        pkg.not_a_name  # noqa: B018


@pytest.mark.parametrize("name", PACKAGES)
def test_exported_callables_have_numpydoc_docstrings(name):
    """Every exported class has a docstring; every exported function with arguments documents them
    in a numpydoc ``Parameters`` section, and one that returns a value has ``Returns``/``Yields``."""
    pkg = importlib.import_module(name)
    missing = []
    for attr in pkg.__all__:
        obj = getattr(pkg, attr)
        if inspect.ismodule(obj) or not callable(obj) or not getattr(obj, "__module__", "").startswith("stereoslam"):
            continue
        doc = inspect.getdoc(obj) or ""
        if not doc.strip():
            missing.append(f"{attr}: no docstring")
        if not inspect.isfunction(obj):
            continue
        sig = inspect.signature(obj)
        if [p for p in sig.parameters if p != "self"] and "Parameters" not in doc:
            missing.append(f"{attr}: no Parameters section")
        if sig.return_annotation not in (None, "None") and "Returns" not in doc and "Yields" not in doc:
            missing.append(f"{attr}: no Returns section")
    assert missing == [], f"{name}: {missing}"


def test_importing_the_package_compiles_nothing_and_stays_light():
    code = ("import sys, stereoslam, stereoslam.stereo, stereoslam.slam, stereoslam.pipeline;"
            "heavy = [m for m in ('numba', 'cv2', 'matplotlib', 'scipy') if m in sys.modules];"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"importing the packages loaded {out}"
