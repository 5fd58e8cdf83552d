"""`stereoslam features` and `stereoslam sparse` end to end (thin shells over the library)."""

from __future__ import annotations

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.cli.main import main
from stereoslam.io.features_io import read_features_csv, read_features_npz
from stereoslam.io.images import read_image, write_image
from stereoslam.io.rig_yaml import write_rig

from ._scenes import blobs_scene, rectilinear_scene


def test_features_cli_writes_csv_and_overlay(tmp_path, capsys):
    img, truth = rectilinear_scene(1)
    write_image(tmp_path / "a.png", img)
    rc = main(["features", str(tmp_path / "a.png"), "--detector", "prewitt", "--out", str(tmp_path / "p.csv"),
               "--png", str(tmp_path / "o.png"), "--census"])
    assert rc == 0
    (fr,) = read_features_csv(tmp_path / "p.csv")
    assert len(fr) == len(truth) and fr.descriptor is not None
    assert read_image(tmp_path / "o.png").shape == img.shape + (3,)
    assert f"{len(truth)} prewitt corners" in capsys.readouterr().out
    rc = main(["features", str(tmp_path / "a.png"), "-d", "harris", "--max", "5", "--out", str(tmp_path / "h.csv"),
               "-p", "quality_level=0.002"])
    assert rc == 0 and len(read_features_csv(tmp_path / "h.csv")[0]) == 5


def test_features_cli_bad_input(tmp_path, capsys):
    write_image(tmp_path / "a.png", rectilinear_scene(0)[0])
    assert main(["features", str(tmp_path / "a.png"), "--detector", "fast"]) == 2
    assert main(["features", str(tmp_path / "a.png"), "--max", "-1"]) == 2
    assert main(["features", str(tmp_path / "missing.png")]) == 2
    assert main(["features", str(tmp_path / "a.png"), "-p", "nonsense=3"]) == 2
    err = capsys.readouterr().err
    assert "--detector must be one of" in err and "--max must be >= 0" in err


def test_sparse_cli_with_rig(tmp_path, capsys):
    big = blobs_scene(3, size=(90, 180))
    d = 8
    left, right = big[:, :160].copy(), big[:, d : d + 160].copy()
    write_image(tmp_path / "l.png", left)
    write_image(tmp_path / "r.png", right)
    rig = StereoRig.from_rectified(200.0, 80.0, 45.0, 0.1, (160, 90))
    write_rig(tmp_path / "rig.yaml", rig)
    rc = main(["sparse", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-D", "32", "--rig",
               str(tmp_path / "rig.yaml"), "--out", str(tmp_path / "s.csv"), "--npz", str(tmp_path / "s.npz")])
    assert rc == 0
    (fr,) = read_features_csv(tmp_path / "s.csv")
    assert fr.columns == ("frame", "timestamp", "u", "v", "d", "X", "Y", "Z", "score", "descriptor")
    inside = fr.u >= d + 4
    assert inside.sum() > 20
    np.testing.assert_allclose(fr.d[inside], d, atol=0.5)
    np.testing.assert_allclose(fr.Z[inside], 200.0 * 0.1 / fr.d[inside].astype(np.float64), rtol=1e-6)
    assert read_features_npz(tmp_path / "s.npz")[0] == fr
    rc = main(["sparse", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-D", "32",
               "--out", str(tmp_path / "n.csv")])
    assert rc == 0 and read_features_csv(tmp_path / "n.csv")[0].X is None
    assert main(["sparse", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-D", "500"]) == 2
    assert "max_disparity" in capsys.readouterr().err


def test_sparse_cli_max_disparity_is_exclusive(tmp_path):
    """``sparse --max-disparity D`` searches d = 0 .. D - 1 (the dense convention): a pair
    shifted by exactly 8 px matches with -D 9, not with -D 8."""
    big = blobs_scene(3, size=(90, 180))
    d = 8
    write_image(tmp_path / "l.png", big[:, :160].copy())
    write_image(tmp_path / "r.png", big[:, d : d + 160].copy())
    found = {}
    for D in (d, d + 1):
        out = tmp_path / f"D{D}.csv"
        assert main(["sparse", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-D", str(D), "--out", str(out)]) == 0
        (fr,) = read_features_csv(out)
        found[D] = int(np.count_nonzero(np.abs(fr.d - d) <= 0.5))
        assert np.all(fr.d < D)
    assert found[d + 1] > 20 and found[d] == 0
