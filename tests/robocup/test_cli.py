import json

import numpy as np

from stereoslam.cli.main import main
from stereoslam.io.images import read_image, write_image
from stereoslam.io.rig_yaml import write_rig
from stereoslam.robocup.colour_table import ColourTable
from stereoslam.sim.robocup_field import FieldCamera, render_field


def _scene(tmp_path):
    cam = FieldCamera(x=-1.0, y=0.0, yaw=0.05, pitch=0.2, height=0.45, size=(320, 240), focal_px=262.5)
    sc = render_field(cam, ball_xy=(1.0, 0.2), seed=3)
    write_image(tmp_path / "l.png", sc.left)
    write_image(tmp_path / "r.png", sc.right)
    write_rig(tmp_path / "rig.yaml", sc.rig)
    return sc


def test_ball_lines_and_stereo_programs(tmp_path, capsys):
    sc = _scene(tmp_path)
    table = tmp_path / "t.toml"
    table.write_text(ColourTable(white=190).to_toml())
    out = tmp_path / "o1"
    assert main(["robocup", str(tmp_path / "l.png"), "--colour-table", str(table), "--out", str(out)]) == 0
    res = json.loads((out / "detections.json").read_text())
    assert res["ball"]["found"] and np.hypot(*(np.array(res["ball"]["centre_uv"]) - sc.ball_uv)) <= 2
    assert read_image(out / "overlay.png").shape == (240, 320, 3)
    assert "white = 190" in (out / "colour_table.toml").read_text()
    out2 = tmp_path / "o2"
    assert main(["robocup", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--program", "stereo-transitions",
                 "--rig", str(tmp_path / "rig.yaml"), "--out", str(out2)]) == 0
    res2 = json.loads((out2 / "detections.json").read_text())
    assert abs(res2["ball_depth_m"] / sc.ball_cam[2] - 1) < 0.05
    assert res2["matches"] and {"row", "disparity", "mean_x", "from", "to", "kind"} <= set(res2["matches"][0])


def test_cli_errors(tmp_path, capsys):
    _scene(tmp_path)
    rc = main(["robocup", str(tmp_path / "l.png"), "--program", "stereo-transitions", "--out", str(tmp_path / "o")])
    assert rc == 2 and "needs a RIGHT image" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[classes.red]\nid = 3\nhue = [240, 10]\n[classes.orange]\nid = 4\nhue = [5, 20]\n")
    rc = main(["robocup", str(tmp_path / "l.png"), "--colour-table", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "overlap" in err and "'red'" in err and "'orange'" in err
