"""Shared fixtures. Real data: the Middlebury 2014 Motorcycle pair shipped in scikit-image."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# Headless everywhere: tests must never try to open a window.
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def run_on_avx2(tmp_path):
    """``run(code)``: run ``code`` in a child Python whose numba generates AVX2 code (haswell
    with its own features only, :func:`stereoslam.bench._codegen.codegen_env`; a numba cache of
    its own, so no native code is reused); the child must exit 0 and print ``ok <CPU name>``."""
    import subprocess
    import sys

    from stereoslam.bench._codegen import codegen_env

    def run(code: str) -> None:
        env = {**os.environ, **codegen_env("haswell"), "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.split() == ["ok", "haswell"]

    return run


@pytest.fixture(scope="session")
def motorcycle():
    """``(left_gray, right_gray, gt)``: uint8 (500, 741) images and float32 left disparity, NaN
    where Middlebury has no ground truth."""
    import cv2
    from skimage import data

    left, right, disp = data.stereo_motorcycle()
    gl = cv2.cvtColor(np.ascontiguousarray(left), cv2.COLOR_RGB2GRAY)
    gr = cv2.cvtColor(np.ascontiguousarray(right), cv2.COLOR_RGB2GRAY)
    gt = np.where(np.isfinite(disp), disp, np.nan).astype(np.float32)
    return gl, gr, gt


@pytest.fixture(scope="session")
def motorcycle_rgb():
    """``(left_rgb, right_rgb)`` uint8 (500, 741, 3)."""
    from skimage import data

    left, right, _ = data.stereo_motorcycle()
    return np.ascontiguousarray(left), np.ascontiguousarray(right)


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The project's ``../shared`` folder; tests using it skip cleanly where it is absent."""
    p = Path(__file__).resolve().parents[1].parent / "shared"
    if not p.is_dir():
        pytest.skip("../shared is not present on this machine")
    return p
