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
    assert png.shape == (40, 81, 3)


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
