"""``stereoslam disparity`` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.stereo.synthetic import textured_plane_pair


@pytest.fixture()
def pair_files(tmp_path):
    from stereoslam.io.images import write_image
    from stereoslam.io.pfm import write_disparity

    p = textured_plane_pair((40, 81), d0=9.0, seed=2)
    write_image(tmp_path / "l.png", np.repeat(p.left[..., None], 3, axis=2))  # colour input
    write_image(tmp_path / "r.png", p.right)
    write_disparity(tmp_path / "gt.pfm", p.disparity)
    return tmp_path


def test_cli_writes_pfm_png_and_json(pair_files, capsys):
    from stereoslam.io.images import read_image
    from stereoslam.io.pfm import read_disparity
    from stereoslam.stereo import compute_disparity

    d = pair_files
    rc = main(["disparity", str(d / "l.png"), str(d / "r.png"), "--method", "sad", "--max-disparity", "17",
               "--min-disparity", "2", "-p", "window=7", "--out", str(d / "o.pfm"), "--png", str(d / "o.png"),
               "--gt", str(d / "gt.pfm"), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["config"]["window"] == 7 and summary["shape"] == [40, 81]
    assert summary["metrics"]["all"]["bad1.0"] < 20
    got = read_disparity(d / "o.pfm")
    want = compute_disparity(read_image(d / "l.png"), read_image(d / "r.png"), "sad", 2, 17, window=7)
    np.testing.assert_array_equal(got, want)
    assert np.isnan(got[:, :2]).all()
    png = read_image(d / "o.png")
    assert png.shape[0] > 40 and png.shape[1] >= 81 and png.shape[2] == 3  # the map above its colour bar


def test_cli_bad_input_exit_code(pair_files, capsys):
    d = pair_files
    rc = main(["disparity", str(d / "l.png"), str(d / "r.png"), "--method", "nope"])
    assert rc == 2
    assert "known methods" in capsys.readouterr().err
    rc = main(["disparity", str(d / "l.png"), str(d / "r.png"), "--max-disparity", "200"])
    assert rc == 2
    rc = main(["disparity", str(d / "l.png"), str(d / "r.png"), "-p", "windw=3", "--method", "sad"])
    assert rc == 2


def test_parse_param():
    from stereoslam.cli.disparity import parse_param

    assert parse_param("window=9") == ("window", 9)
    assert parse_param("census-window=9x7") == ("census_window", (9, 7))
    assert parse_param("adaptive_p2=true") == ("adaptive_p2", True)
    assert parse_param("sigma=2.5") == ("sigma", 2.5)
    assert parse_param("lr_check=cost") == ("lr_check", "cost")


REAL = __import__("pathlib").Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


def test_out_suffix_picks_the_format(pair_files, capsys):
    import cv2

    from stereoslam.io.disparity_file import read_disparity_file
    from stereoslam.io.images import read_image
    from stereoslam.stereo import compute_disparity

    d = pair_files
    args = ["disparity", str(d / "l.png"), str(d / "r.png"), "-m", "sad", "-D", "17", "-p", "window=7", "-q"]
    want = compute_disparity(read_image(d / "l.png"), read_image(d / "r.png"), "sad", 0, 17, window=7)
    for suffix in (".pfm", ".png", ".npy"):
        assert main([*args, "-o", str(d / f"o{suffix}")]) == 0
        # integer d is exact in every format; KITTI's PNG keeps d = 0 valid as its smallest value, 1/256 px
        stored = np.where(want == 0, 1 / 256, want) if suffix == ".png" else want
        np.testing.assert_array_equal(read_disparity_file(d / f"o{suffix}"), stored)
    assert capsys.readouterr().out == ""  # -q
    raw = (d / "o.png").read_bytes()
    assert raw.startswith(b"\x89PNG") and not raw.startswith(b"Pf")
    v = cv2.imread(str(d / "o.png"), cv2.IMREAD_UNCHANGED)
    assert v.dtype == np.uint16
    np.testing.assert_array_equal(v, np.where(np.isfinite(want), np.maximum(np.nan_to_num(want) * 256, 1), 0))
    rc = main([*args, "-o", str(d / "o.tif")])
    assert rc == 2 and "expected one of .pfm, .png, .npy" in capsys.readouterr().err
    assert not (d / "o.tif").exists()


def _both_paths(tmp_path, left, right, gt, method, dmax, capsys):
    """eval-disparity figures of `disparity -o x.png` + a KITTI PNG GT, and of the PFM path."""
    from stereoslam.io.disparity_file import write_disparity_file

    figures = {}
    for suffix in (".png", ".pfm"):
        write_disparity_file(tmp_path / f"gt{suffix}", gt)
        x = tmp_path / f"x{suffix}"
        assert main(["disparity", str(left), str(right), "-m", method, "-D", str(dmax), "-o", str(x), "-q"]) == 0
        assert main(["eval-disparity", str(x), str(tmp_path / f"gt{suffix}"), "--json"]) == 0
        figures[suffix] = json.loads(capsys.readouterr().out)
    return figures[".png"], figures[".pfm"]


def test_kitti_png_path_matches_pfm_path_synthetic(tmp_path, capsys):
    # sgm refines to subpixel and the plane's GT is continuous: the KITTI PNG rounds both to 1/256 px,
    # so each error moves by at most 1/256 px; only pixels that close to a threshold may change side.
    from stereoslam.io.images import read_image, write_image
    from stereoslam.io.pfm import read_disparity

    p = textured_plane_pair((60, 120), d0=9.0, gx=0.03, gy=0.02, seed=4, noise=1.0)
    write_image(tmp_path / "l.png", p.left)
    write_image(tmp_path / "r.png", p.right)
    png, pfm = _both_paths(tmp_path, tmp_path / "l.png", tmp_path / "r.png", p.disparity, "sgm", 32, capsys)
    assert png["n_gt"] == pfm["n_gt"] == p.disparity.size and png["n_valid"] == pfm["n_valid"]
    assert png["all"]["density"] == pfm["all"]["density"]
    assert abs(png["all"]["avgerr"] - pfm["all"]["avgerr"]) <= 1 / 256
    est = read_disparity(tmp_path / "x.pfm")
    err, n = np.abs(est - p.disparity), p.disparity.size
    for key, thr in (("bad0.5", 0.5), ("bad1.0", 1.0), ("bad2.0", 2.0), ("bad4.0", 4.0),
                     ("d1", np.maximum(3.0, 0.05 * p.disparity))):
        near = 100 * np.count_nonzero(np.abs(err - thr) <= 1 / 128) / n
        assert abs(png["all"][key] - pfm["all"][key]) <= near, key
    assert pfm["all"]["bad1.0"] < 10 and 0 < pfm["all"]["bad0.5"]  # the case is not trivial
    assert read_image(tmp_path / "l.png").shape == (60, 120)


def test_kitti_png_path_matches_pfm_path_real(tmp_path, capsys):
    """`disparity -o x.png` + `eval-disparity x.png disp_occ_0/...png` equals the PFM path on KITTI 2015."""
    k = REAL / "kitti2015" / "training"
    if not k.is_dir():
        pytest.skip(f"real KITTI 2015 data not present at {k}")
    from stereoslam.io.disparity_file import read_disparity_file

    gt = read_disparity_file(k / "disp_occ_0" / "000046_10.png")
    # sad's integer disparities and KITTI's 1/256-px GT are stored exactly by both formats; only
    # d = 0 becomes 1/256 px in the PNG (value 0 means "invalid" there), which moves avgerr alone
    png, pfm = _both_paths(tmp_path, k / "image_2" / "000046_10.png", k / "image_3" / "000046_10.png", gt,
                           "sad", 80, capsys)
    for key in ("bad0.5", "bad1.0", "bad2.0", "bad4.0", "d1", "density"):
        assert png["all"][key] == pfm["all"][key], key
    assert png["n_gt"] == pfm["n_gt"] == np.isfinite(gt).sum()
    assert png["all"]["avgerr"] == pytest.approx(pfm["all"]["avgerr"], abs=1 / 256)
    assert 20 < pfm["all"]["d1"] < 60  # sad without a left-right check on a street scene


def test_eval_disparity_8bit_gt_needs_scale(tmp_path, capsys):
    import cv2

    from stereoslam.io.disparity_file import write_disparity_file

    gt = np.full((8, 10), 5.0, np.float32)
    gt[0, 0] = np.nan
    cv2.imwrite(str(tmp_path / "gt8.png"), np.nan_to_num(gt * 4).astype(np.uint8))
    est = gt + 1.5
    write_disparity_file(tmp_path / "e.npy", est)
    rc = main(["eval-disparity", str(tmp_path / "e.npy"), str(tmp_path / "gt8.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "8-bit PNG" in err and "--gt-scale" in err and err.count("\n") == 1
    assert main(["eval-disparity", str(tmp_path / "e.npy"), str(tmp_path / "gt8.png"), "--gt-scale", "4",
                 "--json", "-o", str(tmp_path / "m.json")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["n_gt"] == 79 and res["all"]["bad1.0"] == 100.0 and res["all"]["bad2.0"] == 0.0
    assert res["all"]["d1"] == 0.0
    assert json.loads((tmp_path / "m.json").read_text()) == res
    assert main(["eval-disparity", str(tmp_path / "e.npy"), str(tmp_path / "gt8.png"), "--gt-scale", "4", "-q"]) == 0
    assert capsys.readouterr().out == ""
