"""The root face: ``import stereoslam as ss`` is cheap and reaches every subpackage lazily (each
package's own face is checked in ``tests/test_public_api.py``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

import stereoslam as ss

SUBPACKAGES = ("camera", "imgproc", "features", "stereo", "geometry", "slam", "robocup", "landmarks", "sim",
               "io", "hw", "pipeline", "bench", "cli")


def test_top_level_lists_and_reaches_subpackages():
    names = dir(ss)
    assert set(SUBPACKAGES) <= set(names) and "__version__" in names and "open_source" in names
    assert ss.__version__ == "0.1.0"
    assert callable(ss.stereo.compute_disparity)
    assert ss.StereoPair.__module__ == "stereoslam.types"
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        _ = ss.nope


def test_import_is_lazy():
    code = ("import sys, stereoslam; "
            "print(sorted(m for m in sys.modules if m.startswith(('stereoslam.', 'numba', 'cv2', 'typer'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['stereoslam._lazy']"
