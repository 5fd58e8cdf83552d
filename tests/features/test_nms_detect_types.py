"""Non-maximum suppression, spacing, subpixel refinement, the dispatcher and Features."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.features import Features, HarrisConfig, detect_corners, make_config
from stereoslam.features.nms import (
    nonmax_suppression_3x3,
    refine_subpixel,
    select_min_distance,
    sort_strongest_first,
)

from ._scenes import rectilinear_scene


def _ref_nms(r, thr, border, strict):
    h, w = r.shape
    out = []
    for y in range(border, h - border):
        for x in range(border, w - border):
            v = r[y, x]
            if not v > thr:
                continue
            ok = True
            for i in (-1, 0, 1):
                for j in (-1, 0, 1):
                    if (i, j) == (0, 0):
                        continue
                    q = r[y + i, x + j]
                    if q > v or (strict and q == v and (i < 0 or (i == 0 and j < 0))):
                        ok = False
            if ok:
                out.append((x, y))
    return out


@pytest.mark.parametrize("strict", [True, False])
def test_nms_equals_python_reference_with_ties(strict):
    rng = np.random.default_rng(2)
    r = rng.integers(0, 6, (25, 31)).astype(np.float32)  # many plateaus
    uv, vals = nonmax_suppression_3x3(r, 2.0, border=2, strict_ties=strict)
    ref = _ref_nms(r, 2.0, 2, strict)
    assert [tuple(p) for p in uv.astype(int).tolist()] == ref
    np.testing.assert_array_equal(vals, [r[y, x] for x, y in ref])


def test_nms_plateau_keeps_one_pixel_when_strict():
    r = np.zeros((7, 7), np.float32)
    r[3, 3] = r[3, 4] = 5.0
    uv, _ = nonmax_suppression_3x3(r, 1.0, strict_ties=True)
    assert uv.tolist() == [[3.0, 3.0]]
    uv, _ = nonmax_suppression_3x3(r, 1.0, strict_ties=False)
    assert uv.tolist() == [[3.0, 3.0], [4.0, 3.0]]


def _ref_greedy(uv, md, mc):
    kept = []
    for i, p in enumerate(uv):
        if mc and len(kept) == mc:
            break
        if md >= 1 and any(np.sum((p - uv[k]) ** 2) < md * md for k in kept):
            continue
        kept.append(i)
    return kept


@pytest.mark.parametrize(("md", "mc"), [(5.0, 0), (7.4, 30), (0.5, 10), (12.6, 0)])
def test_min_distance_equals_brute_force(md, mc):
    rng = np.random.default_rng(4)
    uv = rng.integers(0, 100, (400, 2)).astype(np.float64)
    got = select_min_distance(uv, md, mc, (100, 100))
    assert got.tolist() == _ref_greedy(uv, md, mc)


@pytest.mark.parametrize("bad", [[100.0, 5.0], [5.0, -1.0], [np.nan, 3.0]])
def test_min_distance_refuses_a_point_outside_the_image(bad):
    uv = np.array([[1.0, 1.0], bad])
    with pytest.raises(InputError, match=r"inside the 100x100 image; point 1"):
        select_min_distance(uv, 5.0, 0, (100, 100))


def test_sort_ties_put_later_raster_position_first():
    uv = np.array([[1, 1], [5, 1], [2, 3]], np.float32)
    vals = np.array([2.0, 2.0, 3.0], np.float32)
    assert sort_strongest_first(uv, vals, 10).tolist() == [2, 1, 0]


def test_subpixel_recovers_a_quadratic_peak():
    y, x = np.mgrid[0:15, 0:15].astype(np.float64)
    x0, y0 = 7.3, 6.8
    r = 100 - (x - x0) ** 2 - 2 * (y - y0) ** 2
    ref = refine_subpixel(r, np.array([[7.0, 7.0]]))
    np.testing.assert_allclose(ref, [[x0, y0]], atol=1e-5)
    edge = refine_subpixel(r, np.array([[0.0, 7.0]]))  # on the frame: unchanged along u
    assert edge[0, 0] == 0.0
    with pytest.raises(InputError, match="inside"):
        refine_subpixel(r, np.array([[20.0, 7.0]]))


def test_detect_corners_dispatches_and_overrides():
    img, _ = rectilinear_scene(0)
    for name in ("prewitt", "harris", "shi-tomasi"):
        f = detect_corners(img, name, max_corners=7)
        assert f.detector == name and len(f) == 7
    a = detect_corners(img, "harris", quality_level=0.2)
    b = detect_corners(img, "harris", config=HarrisConfig(quality_level=0.2))
    assert a == b and len(a) < len(detect_corners(img, "harris"))
    assert make_config("prewitt", edge_threshold=50).edge_threshold == 50


def test_one_detector_table():
    """The CLI's names are the keys of DETECTORS; config fields raise ConfigError naming them."""
    from stereoslam.cli.features import DETECTOR_NAMES
    from stereoslam.features import DETECTORS, PrewittConfig, ShiTomasiConfig

    assert DETECTOR_NAMES == tuple(DETECTORS)
    for bad, field in ((dict(k=0.3), "k"), (dict(border=0), "border"), (dict(window_size=4), "window_size"),
                       (dict(quality_level=1.0), "quality_level"), (dict(normalize=1), "normalize")):
        with pytest.raises(ConfigError, match=field):
            HarrisConfig(**bad)
    with pytest.raises(ConfigError, match="edge_threshold"):
        PrewittConfig(edge_threshold=765)
    with pytest.raises(ConfigError, match="threshold"):
        ShiTomasiConfig(threshold=float("nan"))


def test_detect_corners_bad_input():
    img = np.zeros((20, 20), np.uint8)
    with pytest.raises(ConfigError, match="unknown detector 'fast'; known detectors: prewitt, harris, shi-tomasi"):
        detect_corners(img, "fast")
    with pytest.raises(ConfigError, match="unknown HarrisConfig"):
        detect_corners(img, "harris", sigmaa=2)
    with pytest.raises(InputError, match="needs a HarrisConfig"):
        detect_corners(img, "harris", config=make_config("prewitt"))
    with pytest.raises(InputError, match="max_corners"):
        detect_corners(img, "shi-tomasi", max_corners=-1)
    with pytest.raises(InputError, match="shape"):  # colour is (H, W, 3) RGB; four channels are refused
        detect_corners(np.zeros((20, 20, 4), np.uint8), "prewitt")
    with pytest.raises(InputError, match="empty"):
        detect_corners(np.zeros((0, 0), np.uint8), "harris")


def test_features_dataclass():
    f = Features(uv=[[1, 2], [3, 4]], score=[0.5, 0.25], descriptor=[7, 9], detector="x")
    assert len(f) == 2 and f.uv.dtype == np.float32 and f.descriptor.dtype == np.uint64
    np.testing.assert_array_equal(f.u, [1, 3])
    s = f.subset(np.array([False, True]))
    assert len(s) == 1 and s.descriptor.tolist() == [9] and s.v.tolist() == [4.0]
    assert len(Features.empty()) == 0
    with pytest.raises(InputError, match="uv"):
        Features(uv=np.zeros((3, 3)), score=np.zeros(3))
    with pytest.raises(InputError, match="score"):
        Features(uv=np.zeros((3, 2)), score=np.zeros(2))
    with pytest.raises(InputError, match="descriptor"):
        Features(uv=np.zeros((3, 2)), score=np.zeros(3), descriptor=np.zeros(1))
    with pytest.raises(InputError, match="mask"):
        f.subset(np.array([True]))


def _colour(grey: np.ndarray) -> np.ndarray:
    """An RGB image whose three channels differ, so that the grey conversion matters."""
    g = grey.astype(np.int32)
    return np.dstack([g, (g * 3) // 4 + 50, 255 - g]).astype(np.uint8)


def test_colour_is_rgb_converted_as_at_every_image_door():
    """RGB (as scikit-image) goes to grey with ITU-R 601 weights, the same for every detector as for
    the dense matchers; OpenCV's BGR is the caller's to convert (cv2.COLOR_BGR2RGB)."""
    import cv2

    from stereoslam._validate import as_gray_u8

    assert as_gray_u8(np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255]]], np.uint8)).tolist() == [[76, 150, 29]]
    grey, _ = rectilinear_scene(3)
    rgb = _colour(grey)
    want_grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    for name in ("prewitt", "harris", "shi-tomasi"):
        got = detect_corners(rgb, name)
        assert len(got) > 10 and got == detect_corners(want_grey, name), name


def test_cli_equals_api_on_a_colour_png(tmp_path, capsys):
    """`stereoslam features` and `stereoslam disparity` on colour PNG files give what the API gives on
    read_image of the same files."""
    from stereoslam.cli.main import main
    from stereoslam.io.features_io import read_features_csv
    from stereoslam.io.images import read_image, write_image
    from stereoslam.io.pfm import read_disparity
    from stereoslam.stereo import compute_disparity
    from stereoslam.stereo.synthetic import textured_plane_pair

    grey, _ = rectilinear_scene(4)
    write_image(tmp_path / "c.png", _colour(grey))
    img = read_image(tmp_path / "c.png")
    assert img.ndim == 3
    for name in ("prewitt", "harris", "shi-tomasi"):
        assert main(["features", str(tmp_path / "c.png"), "-d", name, "-o", str(tmp_path / "f.csv")]) == 0
        (frame,) = read_features_csv(tmp_path / "f.csv")
        want = detect_corners(img, name)
        np.testing.assert_array_equal(np.stack([frame.u, frame.v], 1), want.uv, err_msg=name)
    p = textured_plane_pair((48, 96), d0=7.0, seed=5)
    write_image(tmp_path / "l.png", _colour(p.left))
    write_image(tmp_path / "r.png", _colour(p.right))
    assert main(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-m", "sad", "-D", "16",
                 "-o", str(tmp_path / "d.pfm"), "-q"]) == 0
    want = compute_disparity(read_image(tmp_path / "l.png"), read_image(tmp_path / "r.png"), "sad", 0, 16)
    np.testing.assert_array_equal(read_disparity(tmp_path / "d.pfm"), want)
    capsys.readouterr()
