"""``stereoslam eval-stereo``: a matcher over every scene of a Middlebury / KITTI tree."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.io.disparity_file import write_disparity_file
from stereoslam.io.images import write_image
from stereoslam.stereo import compute_disparity
from stereoslam.stereo.dataset_eval import find_scenes, mean_rows
from stereoslam.stereo.metrics import evaluate_disparity
from stereoslam.stereo.postprocess import fill_holes_background
from stereoslam.stereo.synthetic import occluder_pair, textured_plane_pair

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


def _rgb(img):
    return np.repeat(img[..., None], 3, axis=2)


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """Two Middlebury scenes (one with a MiddEval3 mask, one with calib.txt's ndisp) and a KITTI
    training folder with two pairs (disp_occ_0 and disp_noc_0); returns (root, {name: pair})."""
    root = tmp_path_factory.mktemp("datasets")
    pairs = {}
    plane = textured_plane_pair((48, 96), d0=6.0, gx=0.05, seed=5)
    mb = root / "middlebury" / "plane"
    write_image(mb / "im0.png", _rgb(plane.left))
    write_image(mb / "im1.png", _rgb(plane.right))
    write_disparity_file(mb / "disp0GT.pfm", plane.disparity)
    write_image(mb / "mask0nocc.png", np.where(plane.occluded, 128, 255).astype(np.uint8))
    pairs["middlebury/plane"] = plane
    box = occluder_pair((48, 96), d_background=4, d_foreground=12, box=(40, 12, 24, 24), seed=6)
    mb = root / "middlebury" / "box"
    write_image(mb / "im0.png", box.left)
    write_image(mb / "im1.png", box.right)
    write_disparity_file(mb / "disp0GT.pfm", box.disparity)
    (mb / "calib.txt").write_text("cam0=[100 0 48; 0 100 24; 0 0 1]\ncam1=[100 0 48; 0 100 24; 0 0 1]\n"
                                  "doffs=0\nbaseline=100\nwidth=96\nheight=48\nndisp=32\n")
    pairs["middlebury/box"] = box
    k = root / "kitti" / "training"
    for i, seed in enumerate((7, 8)):
        p = occluder_pair((40, 120), d_background=5, d_foreground=20, box=(50, 8, 30, 24), seed=seed)
        name = f"{i:06d}_10.png"
        write_image(k / "image_2" / name, _rgb(p.left))
        write_image(k / "image_3" / name, _rgb(p.right))
        write_disparity_file(k / "disp_occ_0" / name, p.disparity)
        write_disparity_file(k / "disp_noc_0" / name, np.where(p.occluded, np.nan, p.disparity))
        pairs[f"kitti/training/{i:06d}_10"] = p
    write_image(k / "image_2" / "000000_11.png", _rgb(p.left))  # a second frame without GT: not a scene
    (root / "notes").mkdir()
    return root, pairs


def _expected(pair, dmax, mask=None, gt=None):
    gt = pair.disparity if gt is None else gt
    d = compute_disparity(_rgb(pair.left), _rgb(pair.right), "sad", 0, dmax, window=7)
    raw = evaluate_disparity(d, gt, mask=mask).all
    filled = evaluate_disparity(fill_holes_background(d), gt, mask=mask).all
    return raw, filled


def test_eval_stereo_tree_json(tree, capsys):
    root, pairs = tree
    assert main(["eval-stereo", str(root), "-m", "sad", "-p", "window=7", "--json", "-q"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["method"] == "sad" and rep["config"]["window"] == 7
    got = {(r["scene"], r["region"]): r for r in rep["scenes"]}
    assert sorted(got) == [("kitti/training/000000_10", "all"), ("kitti/training/000000_10", "nonocc"),
                           ("kitti/training/000001_10", "all"), ("kitti/training/000001_10", "nonocc"),
                           ("middlebury/box", "all"), ("middlebury/plane", "all"), ("middlebury/plane", "nonocc")]
    # the searched range: calib.txt's ndisp, else the smallest multiple of 16 above the GT maximum
    assert (got["middlebury/box", "all"]["max_disparity"], got["middlebury/box", "all"]["max_disparity_from"]) \
        == (32, "ndisp")
    plane = pairs["middlebury/plane"]
    assert plane.disparity.max() == pytest.approx(10.75)
    assert (got["middlebury/plane", "all"]["max_disparity"], got["middlebury/plane", "all"]["max_disparity_from"]) \
        == (16, "gt")
    assert got["kitti/training/000000_10", "all"]["max_disparity"] == 32  # GT max 20 -> 32
    # figures equal the metrics of a direct run, per region
    for (scene, region), r in got.items():
        p = pairs[scene]
        if scene.startswith("kitti"):
            gt = np.where(p.occluded, np.nan, p.disparity) if region == "nonocc" else p.disparity
            raw, filled = _expected(p, r["max_disparity"], gt=gt)
        else:
            raw, filled = _expected(p, r["max_disparity"], mask=~p.occluded if region == "nonocc" else None)
        assert r["n_gt"] == (np.count_nonzero(~p.occluded) if region == "nonocc" else p.disparity.size)
        for key in ("bad1.0", "bad2.0", "bad4.0", "d1"):
            assert r[f"raw_{key}"] == pytest.approx(raw[key], abs=1e-9), (scene, region, key)
            assert r[f"filled_{key}"] == pytest.approx(filled[key], abs=1e-9), (scene, region, key)
        assert r["avgerr"] == pytest.approx(raw["avgerr"]) and r["density"] == pytest.approx(raw["density"])
        assert r["ms"] > 0
    means = {m["region"]: m for m in rep["mean"]}
    assert means["all"]["n_scenes"] == 4 and means["nonocc"]["n_scenes"] == 3
    assert means["all"]["raw_bad2.0"] == pytest.approx(np.mean([r["raw_bad2.0"] for r in rep["scenes"]
                                                                if r["region"] == "all"]))
    assert rep["mean"] == json.loads(json.dumps(mean_rows(rep["scenes"])))


def test_eval_stereo_reports_and_table(tree, tmp_path, capsys):
    root, _ = tree
    assert main(["eval-stereo", str(root / "middlebury"), "-m", "sad", "-D", "24", "-o", str(tmp_path / "r.csv")]) == 0
    out = capsys.readouterr().out
    assert "all pixels with ground truth" in out and "non-occluded pixels" in out and "mean of 2" in out
    assert "smallest multiple of 16 above the ground truth's maximum" in " ".join(out.split())  # rich wraps
    rows = list(csv.DictReader((tmp_path / "r.csv").read_text().splitlines()))
    assert [(r["scene"], r["region"]) for r in rows] == [("box", "all"), ("plane", "all"), ("plane", "nonocc"),
                                                          ("mean of 2", "all"), ("mean of 1", "nonocc")]
    assert {r["max_disparity"] for r in rows[:3]} == {"24"} and {r["max_disparity_from"] for r in rows[:3]} == {"user"}
    plane = root / "middlebury" / "plane"
    assert main(["eval-stereo", str(plane), "-m", "sad", "-q", "-o", str(tmp_path / "r.json")]) == 0
    assert capsys.readouterr().out == ""
    rep = json.loads((tmp_path / "r.json").read_text())
    assert [r["scene"] for r in rep["scenes"]] == ["plane", "plane"]


def test_eval_stereo_bad_input(tmp_path, tree, capsys):
    rc = main(["eval-stereo", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "no stereo scene found" in err and err.count("\n") == 1
    rc = main(["eval-stereo", str(tree[0] / "middlebury"), "-m", "sad", "-q", "-o", str(tmp_path / "r.txt")])
    assert rc == 2 and "unknown suffix '.txt'; expected one of .csv, .json" in capsys.readouterr().err
    rc = main(["eval-stereo", str(tree[0]), "-m", "nope"])
    assert rc == 2 and "known methods" in capsys.readouterr().err
    assert main(["eval-stereo", str(tmp_path / "missing")]) == 2


def test_eval_stereo_real_scenes(capsys):
    if not REAL.is_dir():
        pytest.skip(f"real data not present at {REAL}")
    assert [r.name for r in find_scenes(REAL)] == [
        "kitti2015/training/000046_10", "middlebury2001/tsukuba", "middlebury2001/venus", "middlebury2003/cones",
        "middlebury2003/teddy", "middlebury2005/Art", "middlebury2005/Dolls", "middlebury2005/Reindeer",
        "middlebury2006/Aloe", "middlebury2006/Baby1", "middlebury2006/Lampshade1"]
    assert main(["eval-stereo", str(REAL), "-m", "sad", "--json", "-q"]) == 0
    rep = json.loads(capsys.readouterr().out)
    got = {(r["scene"], r["region"]): r for r in rep["scenes"]}
    assert {s for s, reg in got if reg == "nonocc"} == {"middlebury2001/tsukuba", "middlebury2001/venus",
                                                       "middlebury2003/cones", "middlebury2003/teddy"}
    # MANIFEST ranges: tsukuba 5-14 px -> 16, venus 3-19.75 -> 32, KITTI 4.87-65.74 -> 80, Art 24.33-74.67 -> 80
    assert {s: got[s, "all"]["max_disparity"] for s in ("middlebury2001/tsukuba", "middlebury2001/venus",
                                                         "kitti2015/training/000046_10", "middlebury2005/Art")} \
        == {"middlebury2001/tsukuba": 16, "middlebury2001/venus": 32, "kitti2015/training/000046_10": 80,
            "middlebury2005/Art": 80}
    for r in rep["scenes"]:
        assert r["raw_d1"] <= r["raw_bad2.0"] <= r["raw_bad1.0"]  # a D1 outlier (> 3 px) is bad-2
    # tsukuba, non-occluded, against a direct run on the files
    from stereoslam.io.disparity_file import read_disparity_file
    from stereoslam.io.images import read_image

    t = REAL / "middlebury2001" / "tsukuba"
    d = compute_disparity(read_image(t / "im0.png"), read_image(t / "im1.png"), "sad", 0, 16)
    want = evaluate_disparity(d, read_disparity_file(t / "disp0GT.pfm"),
                              mask=read_image(t / "mask0nocc.png", mode="gray") == 255).all
    r = got["middlebury2001/tsukuba", "nonocc"]
    assert r["raw_bad2.0"] == pytest.approx(want["bad2.0"]) and r["raw_d1"] == pytest.approx(want["d1"])
    assert r["n_gt"] / (384 * 288) == pytest.approx(0.773, abs=0.001)  # MANIFEST: nonocc 77.3 %


def test_a_peer_callable_runs_the_same_scene_loop_as_a_method():
    from stereoslam.stereo.dataset_eval import StereoScene, evaluate_scenes

    p = textured_plane_pair((48, 80), d0=7.0, gx=0.02, seed=5)
    scenes = [StereoScene("plane", p.left, p.right, {"all": (p.disparity, None)})]
    calls = []

    def match(left, right, dmax):
        calls.append((left.shape, dmax))
        return compute_disparity(left, right, "census", 0, dmax)

    by_method = evaluate_scenes(scenes, "census", max_disparity=16)
    by_match = evaluate_scenes(scenes, "peer", max_disparity=16, match=match)
    assert calls == [((48, 80), 16), ((48, 80), 16)]  # the warm-up call (64 rows: all of this image), the scene
    drop = ("ms", "cpu_ms")
    assert [{k: v for k, v in r.items() if k not in drop} for r in by_match] == \
        [{k: v for k, v in r.items() if k not in drop} for r in by_method]


def test_repeats_time_every_call_and_evaluate_the_same_disparity():
    from stereoslam.errors import ConfigError
    from stereoslam.stereo.dataset_eval import StereoScene, evaluate_scenes

    p = textured_plane_pair((48, 80), d0=7.0, gx=0.02, seed=5)
    scenes = [StereoScene("plane", p.left, p.right, {"all": (p.disparity, None)})]
    calls = []

    def match(left, right, dmax):
        calls.append(dmax)
        return compute_disparity(left, right, "census", 0, dmax)

    once = evaluate_scenes(scenes, "peer", max_disparity=16, match=match, warmup=False)
    thrice = evaluate_scenes(scenes, "peer", max_disparity=16, match=match, warmup=False, repeats=3)
    assert calls == [16] * 4
    drop = ("ms", "cpu_ms")
    assert [{k: v for k, v in r.items() if k not in drop} for r in thrice] == \
        [{k: v for k, v in r.items() if k not in drop} for r in once]
    with pytest.raises(ConfigError, match="repeats must be an integer"):
        evaluate_scenes(scenes, "census", max_disparity=16, repeats=0)
