"""``stereoslam calibrate`` and ``stereoslam rectify`` end to end on rendered chessboards."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.chessboard import BoardSpec
from stereoslam.cli.main import main
from stereoslam.io.images import read_image, write_image
from stereoslam.sim.chessboard import RenderConfig, ViewsConfig, synthetic_rig, synthetic_views

BOARD = BoardSpec(9, 6, 0.02)


@pytest.fixture(scope="module")
def board_images(tmp_path_factory):
    rig = synthetic_rig((320, 240), seed=1)
    views = synthetic_views(rig, BOARD, ViewsConfig(n_views=8, distance=(0.25, 0.4), max_tilt_deg=40,
                                                    min_tilt_deg=15, seed=11))
    root = tmp_path_factory.mktemp("calib")
    for i in range(len(views)):
        left, right = views.render(i, RenderConfig(blur_sigma=0.5, noise_sigma=1.0), seed=i)
        write_image(root / "L" / f"{i:02d}.png", left)
        write_image(root / "R" / f"{i:02d}.png", right)
    return root, rig


def test_calibrate_stereo_and_rectify(board_images, capsys):
    from stereoslam.io.rig_yaml import read_rig

    root, rig = board_images
    out = root / "rig.yaml"
    rc = main(["calibrate", "--left", str(root / "L" / "*.png"), "--right", str(root / "R"),
               "--board", "9x6", "--square", "0.02", "--out", str(out), "--report", str(root / "calib.png")])
    captured = capsys.readouterr()
    text = captured.out
    assert rc == 0, text
    # progress on stderr (plain lines: not a terminal), ending on every image searched
    assert captured.err.splitlines()[-1].startswith("chessboards: 16/16 images")
    est = read_rig(out)
    assert abs(est.baseline / rig.baseline - 1) < 0.01
    np.testing.assert_allclose([est.left.fx, est.right.fx], [rig.left.fx, rig.right.fx], rtol=0.01)
    assert "stereo: rms" in text and (root / "calib.png").stat().st_size > 10_000

    rc = main(["rectify", "--rig", str(out), str(root / "L"), str(root / "R"), "--out-dir", str(root / "rect")])
    assert rc == 0
    files = sorted((root / "rect" / "left").glob("*.png"))
    assert len(files) == 8 and read_image(files[0]).shape == (240, 320)
    rect_rig = read_rig(root / "rect" / "rig_rectified.yaml")
    assert rect_rig.rectified and abs(rect_rig.baseline / rig.baseline - 1) < 0.01
    # two single files work too
    rc = main(["rectify", "--rig", str(out), str(root / "L" / "00.png"), str(root / "R" / "00.png"),
               "--out-dir", str(root / "one"), "--method", "opencv"])
    assert rc == 0 and (root / "one" / "right" / "00.png").is_file()


def test_calibrate_single_camera(board_images, capsys):
    from stereoslam.io.rig_yaml import read_camera_info

    root, rig = board_images
    out = root / "cam.yaml"
    capsys.readouterr()
    rc = main(["calibrate", "--left", str(root / "L"), "--board", "9x6", "--square", "0.02", "-o", str(out), "-q"])
    assert rc == 0 and capsys.readouterr().err == ""  # -q: no progress
    cam, _, _ = read_camera_info(out)
    np.testing.assert_allclose(cam.fx, rig.left.fx, rtol=0.01)


def test_cli_errors_are_one_line(board_images, tmp_path, capsys):
    root, _ = board_images
    rc = main(["calibrate", "--left", str(tmp_path / "none*.png"), "--out", str(tmp_path / "x.yaml")])
    assert rc == 2 and "no images match" in capsys.readouterr().err
    rc = main(["calibrate", "--left", str(root / "L"), "--board", "7x5", "--square", "0.02",
               "--out", str(tmp_path / "x.yaml")])
    err = capsys.readouterr().err
    assert rc == 2 and "not found in any of the 8 views (00.png" in err
    rc = main(["calibrate", "--left", str(root / "L"), "--board", "9by6", "--out", str(tmp_path / "x.yaml")])
    assert rc == 2
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\n---\nimage_width: 320\n")
    rc = main(["rectify", "--rig", str(tmp_path / "bad.yaml"), str(root / "L"), str(root / "R"),
               "--out-dir", str(tmp_path / "o")])
    assert rc == 2 and "missing fields" in capsys.readouterr().err


def test_rectify_a_dataset_source(tmp_path, capsys):
    from stereoslam.io.rig_yaml import write_rig

    rig = synthetic_rig((741, 500), seed=2)
    write_rig(tmp_path / "rig.yaml", rig)
    rc = main(["rectify", "--rig", str(tmp_path / "rig.yaml"), "middlebury:motorcycle",
               "--out-dir", str(tmp_path / "out"), "--alpha", "0.5"])
    assert rc == 0, capsys.readouterr()
    files = list((tmp_path / "out" / "left").glob("*.png"))
    assert len(files) == 1 and read_image(files[0]).shape == (500, 741, 3)
    import json

    meta = json.loads((tmp_path / "out" / "rectify.json").read_text())
    assert meta["method"] == "fusiello" and meta["alpha"] == 0.5
    # without --rig the source's own (already rectified) calibration is used
    rc = main(["rectify", "middlebury:motorcycle", "--out-dir", str(tmp_path / "own")])
    assert rc == 0
    rc = main(["rectify", str(tmp_path / "out" / "left" / files[0].name), str(files[0]),
               "--out-dir", str(tmp_path / "x")])
    assert rc == 2 and "pass --rig" in capsys.readouterr().err
