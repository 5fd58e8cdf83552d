"""The optional Pandora + libSGM peer of ``bench stereo`` (runs where the ``pandora`` extra is installed)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from stereoslam.bench._pandora import pandora_available, pandora_disparity
from stereoslam.errors import InputError, MissingExtraError
from stereoslam.stereo.synthetic import textured_plane_pair


def test_bad_input_is_refused_before_pandora_is_needed():
    img = np.zeros((20, 30), np.uint8)
    with pytest.raises(InputError, match="right image must be uint8; got float32"):
        pandora_disparity(img, img.astype(np.float32), 16)
    with pytest.raises(InputError, match="max_disparity must be smaller than the image width 30; got 40"):
        pandora_disparity(img, img, 40)


def test_without_the_extra_one_line_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandora", None)  # import pandora raises ImportError
    img = np.zeros((20, 30), np.uint8)
    with pytest.raises(MissingExtraError, match=r"pip install 'stereoslam\[pandora\]'"):
        pandora_disparity(img, img, 16)
    assert not pandora_available()


@pytest.mark.skipif(not pandora_available(), reason="the pandora extra (Pandora + libSGM) is not installed")
def test_pandora_finds_a_textured_planes_left_referenced_disparity():
    p = textured_plane_pair((80, 120), d0=9.0, gx=0.02, seed=3)
    d = pandora_disparity(p.left, p.right, 24)
    assert d.shape == p.left.shape and d.dtype == np.float32
    inner = np.zeros(d.shape, bool)
    inner[8:-8, 36:-8] = True  # away from Pandora's border and the band x < D
    ok = np.isfinite(d) & inner
    assert ok.sum() > 0.9 * inner.sum()
    assert np.mean(np.abs(d[ok] - p.disparity[ok]) < 1.0) > 0.98  # x_right = x_left - d, d > 0
