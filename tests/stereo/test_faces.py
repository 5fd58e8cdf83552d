"""The stereo method table is cheap to import (the lazy faces of every package are checked in
``tests/test_public_api.py``)."""

from __future__ import annotations

import subprocess
import sys


def test_method_table_is_cheap_to_import():
    """The CLI reads the method names from the registry at start-up: no numba, no OpenCV."""
    code = ("import sys; from stereoslam.stereo import METHODS; import stereoslam.features, stereoslam.imgproc; "
            "print(sorted(m for m in sys.modules if m.startswith(('numba', 'cv2'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
