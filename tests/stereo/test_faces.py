"""Public faces of stereo, features and imgproc: lazy re-exports that list what they export."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest


@pytest.mark.parametrize("package", ["stereo", "features", "imgproc"])
def test_packages_export_what_they_list(package):
    mod = importlib.import_module(f"stereoslam.{package}")
    assert mod.__all__ and sorted(mod.__all__) == sorted(dir(mod))
    for name in mod.__all__:
        assert getattr(mod, name) is not None
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        _ = mod.nope


def test_method_table_is_cheap_to_import():
    """The CLI reads the method names from the registry at start-up: no numba, no OpenCV."""
    code = ("import sys; from stereoslam.stereo import METHODS; import stereoslam.features, stereoslam.imgproc; "
            "print(sorted(m for m in sys.modules if m.startswith(('numba', 'cv2'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
