"""Kalomiros and Lygouras's Prewitt-AND corners: exact integer references and accuracy on known corners."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from stereoslam.errors import ConfigError, InputError
from stereoslam.features import (
    PrewittConfig,
    detect_prewitt,
    prewitt_corner_maps,
    thin_corner_map,
)

from ._scenes import blobs_scene, rectilinear_scene


def _ref_maps(img, T):
    """Plain numpy version of steps 1-3."""
    f = img.astype(np.int32)
    gx = np.zeros_like(f)
    gy = np.zeros_like(f)
    gx[1:-1, 1:-1] = (f[:-2, 2:] + f[1:-1, 2:] + f[2:, 2:]) - (f[:-2, :-2] + f[1:-1, :-2] + f[2:, :-2])
    gy[1:-1, 1:-1] = (f[2:, :-2] + f[2:, 1:-1] + f[2:, 2:]) - (f[:-2, :-2] + f[:-2, 1:-1] + f[:-2, 2:])
    ev = (np.abs(gx) > T).astype(np.uint8)
    eh = (np.abs(gy) > T).astype(np.uint8)
    return gx, gy, ev, eh, ev & eh


def _ref_thin_step(m, rule):
    """Rules a-c with scipy: correlate with the Prewitt masks (zeros outside)."""
    px = np.array([[-1, 0, 1]] * 3)
    cx = ndimage.correlate(m.astype(np.int32), px, mode="constant", cval=0)
    cy = ndimage.correlate(m.astype(np.int32), px.T, mode="constant", cval=0)
    if rule == "signed":
        remove = (cx > 1) | (cy > 1)
    else:
        remove = (np.abs(cx) > 1) | (np.abs(cy) > 1)
    return ((m != 0) & ~remove).astype(np.uint8)


def _ref_thin(m, rule, max_iter=64):
    cur = m.astype(np.uint8)
    n = 0
    for _ in range(max_iter):
        nxt = _ref_thin_step(cur, rule)
        if np.array_equal(nxt, cur):
            break
        cur = nxt
        n += 1
    return cur, n


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("T", [40, 96])
def test_maps_equal_integer_reference(seed, T):
    img = blobs_scene(seed) if seed else rectilinear_scene(seed)[0]
    maps = prewitt_corner_maps(img, PrewittConfig(edge_threshold=T))
    gx, gy, ev, eh, am = _ref_maps(img, T)
    np.testing.assert_array_equal(maps.gx, gx)
    np.testing.assert_array_equal(maps.gy, gy)
    np.testing.assert_array_equal(maps.edge_v, ev)
    np.testing.assert_array_equal(maps.edge_h, eh)
    np.testing.assert_array_equal(maps.and_map, am)
    thin, n = _ref_thin(am, "signed")
    np.testing.assert_array_equal(maps.thinned, thin)
    assert maps.iterations == n
    assert am.sum() > maps.thinned.sum() > 0


@pytest.mark.parametrize("rule", ["signed", "absolute"])
def test_thinning_equals_reference_on_random_maps(rule):
    rng = np.random.default_rng(7)
    m = (rng.random((40, 50)) < 0.35).astype(np.uint8)
    out, n = thin_corner_map(m, rule)
    ref, nref = _ref_thin(m, rule)
    np.testing.assert_array_equal(out, ref)
    assert n == nref and n >= 1


def test_thinning_known_cases():
    m = np.zeros((8, 8), np.uint8)
    m[2:4, 3:5] = 1  # 2x2 spot -> its bottom-right pixel
    out, _ = thin_corner_map(m)
    assert list(zip(*np.nonzero(out), strict=True)) == [(3, 4)]
    out, _ = thin_corner_map(m, "absolute")  # the symmetric reading erases even-sized blobs
    assert out.sum() == 0
    m[:] = 0
    m[2:5, 2:5] = 1
    out, _ = thin_corner_map(m, "absolute")  # 3x3 -> centre in one pass
    assert list(zip(*np.nonzero(out), strict=True)) == [(3, 3)]


def test_signed_thinning_never_deletes_a_blob():
    rng = np.random.default_rng(11)
    m = (ndimage.gaussian_filter(rng.random((60, 60)), 1.2) > 0.55).astype(np.uint8)
    labels, n = ndimage.label(m, structure=np.ones((3, 3)))
    out, _ = thin_corner_map(m)
    survivors = set(np.unique(labels[out != 0]).tolist())
    assert n > 5 and survivors == set(range(1, n + 1))
    assert np.all(m[out != 0] == 1)  # thinning only removes


def test_every_true_corner_found_and_detections_are_spaced():
    for seed in (0, 1, 2):
        img, truth = rectilinear_scene(seed)
        f = detect_prewitt(img)
        assert len(truth) >= 20
        d_truth, _ = cKDTree(f.uv).query(truth)
        assert d_truth.max() <= 1.5, f"seed {seed}: a corner was missed by {d_truth.max():.2f} px"
        d_nn, _ = cKDTree(f.uv).query(f.uv, k=2)
        assert d_nn[:, 1].min() > 2.0
        d_det, _ = cKDTree(truth).query(f.uv)
        assert d_det.max() <= 1.5  # and nothing but corners
        assert np.all(np.diff(f.score) <= 0)


def test_subpixel_moves_towards_the_geometric_corner():
    img, truth = rectilinear_scene(4)
    plain = detect_prewitt(img)
    sub = detect_prewitt(img, PrewittConfig(subpixel=True))
    e0 = cKDTree(truth).query(plain.uv)[0]
    e1 = cKDTree(truth).query(sub.uv)[0]
    assert e1.mean() < e0.mean() and e1.max() <= 1.5


def test_max_corners_and_strength_map():
    img, _ = rectilinear_scene(0)
    full = detect_prewitt(img)
    top = detect_prewitt(img, max_corners=5)
    assert len(top) == 5 and np.array_equal(top.uv, full.uv[:5])
    maps = prewitt_corner_maps(img)
    s = maps.strength
    assert s.dtype == np.int16 and np.all(s[maps.and_map == 0] == 0)
    assert full.score[0] == s.max()


def test_bad_inputs():
    with pytest.raises(InputError, match="shape"):  # colour is (H, W, 3) RGB; four channels are refused
        detect_prewitt(np.zeros((10, 10, 4), np.uint8))
    with pytest.raises(InputError, match="empty"):
        detect_prewitt(np.zeros((0, 10), np.uint8))
    with pytest.raises(InputError, match="max_corners"):
        detect_prewitt(np.zeros((10, 10), np.uint8), max_corners=-1)
    with pytest.raises(ConfigError):
        PrewittConfig(edge_threshold=800)
    with pytest.raises(ConfigError):
        PrewittConfig(rule="majority")
    with pytest.raises(InputError, match="0 and 1"):
        thin_corner_map(np.full((4, 4), 2, np.uint8))
    assert len(detect_prewitt(np.zeros((10, 10), np.uint8))) == 0


def test_blob_points_equal_scipy_reference():
    from stereoslam.features.prewitt import blob_points

    rng = np.random.default_rng(5)
    m = (ndimage.gaussian_filter(rng.random((50, 70)), 1.0) > 0.56).astype(np.uint8)
    strength = rng.integers(0, 500, m.shape).astype(np.int16)
    labels, n = ndimage.label(m, structure=np.ones((3, 3)))
    idx = np.arange(1, n + 1)
    com = np.asarray(ndimage.center_of_mass(m, labels, idx))
    mx = np.asarray(ndimage.maximum(strength, labels, idx))
    order = np.lexsort((idx, -mx))
    uv, score = blob_points(m, strength)
    assert n > 10 and len(uv) == n
    np.testing.assert_allclose(uv, com[order][:, ::-1], atol=1e-5)
    np.testing.assert_array_equal(score, mx[order])
