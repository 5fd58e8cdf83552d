"""Fixtures of the batch tests: tiny Middlebury-layout scenes written into a test's folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stereoslam.io.disparity_file import write_disparity_file
from stereoslam.io.images import write_image
from stereoslam.stereo.synthetic import occluder_pair


@pytest.fixture
def write_scene():
    """``write_scene(folder, seed)``: a 48 x 96 Middlebury-layout scene (im0.png, im1.png,
    disp0GT.pfm, mask0nocc.png) of a box in front of a plane."""

    def write(folder: Path, seed: int) -> None:
        p = occluder_pair((48, 96), d_background=4, d_foreground=12, box=(40, 12, 24, 24), seed=seed)
        write_image(folder / "im0.png", p.left)
        write_image(folder / "im1.png", p.right)
        write_disparity_file(folder / "disp0GT.pfm", p.disparity)
        write_image(folder / "mask0nocc.png", np.where(p.occluded, 128, 255).astype(np.uint8))

    return write
