"""Headless Chromium helpers for the report tests (skip cleanly where Chromium is absent)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    pytest.skip("headless Chromium is not installed (.ci/run installs Debian's chromium)")


_PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute('data-images', imgs.length + '/' + ok);
});
</script>"""


def _run(args, timeout=90):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout, check=False)


def images_loaded(report: Path, tmp: Path) -> tuple[int, int]:
    """(number of <img>, number that decoded) as Chromium sees the page."""
    probe = tmp / "probe.html"
    probe.write_text(report.read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    res = _run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000",
                "--dump-dom", probe.as_uri()])
    m = re.search(r'data-images="(\d+)/(\d+)"', res.stdout)
    assert m, f"chromium did not render the page: {res.stderr[-500:]}"
    return int(m.group(1)), int(m.group(2))


def screenshot(report: Path, out_png: Path, size=(1200, 2000)) -> np.ndarray:
    """Screenshot of the page as an RGB array."""
    res = _run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                f"--window-size={size[0]},{size[1]}", f"--screenshot={out_png}", report.as_uri()])
    assert out_png.is_file(), f"chromium made no screenshot: {res.stderr[-500:]}"
    from stereoslam.io.images import read_image

    return read_image(out_png, mode="rgb")
