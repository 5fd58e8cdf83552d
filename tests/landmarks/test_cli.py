import json

from stereoslam.cli.main import main
from stereoslam.io.images import read_image, write_image
from stereoslam.io.rig_yaml import write_rig
from stereoslam.landmarks.localise import write_landmark_map
from stereoslam.landmarks.pattern import LandmarkSpec, render_landmark
from stereoslam.sim.landmark_scene import localisation_scene


def test_make_writes_png_and_svg(tmp_path, capsys):
    out = tmp_path / "card.png"
    assert main(["landmarks", "make", "--id", "17", "--out", str(out), "--px-per-m", "1000"]) == 0
    img = read_image(out, mode="gray")
    assert (img == render_landmark(17, LandmarkSpec(), px_per_m=1000)).all()
    assert (tmp_path / "card.svg").read_text().startswith("<svg")
    assert main(["landmarks", "make", "--id", "64", "--out", str(out)]) == 2
    assert "0..63" in capsys.readouterr().err


def test_detect_with_rig_and_map(tmp_path, capsys):
    sc, lmap = localisation_scene(7, distance=2.0)
    write_image(tmp_path / "v.png", sc.image)
    write_rig(tmp_path / "rig.yaml", sc.camera.rig())
    write_landmark_map(tmp_path / "map.yaml", lmap)
    args = ["landmarks", "detect", str(tmp_path / "v.png"), "--rig", str(tmp_path / "rig.yaml"), "--map",
            str(tmp_path / "map.yaml"), "-o", str(tmp_path / "r.json")]
    assert main(args) == 0
    res = json.loads((tmp_path / "r.json").read_text())
    assert sorted(d["id"] for d in res["landmarks"]) == sorted(lmap)
    assert abs(res["pose"]["x"] - sc.pose[0]) < 0.05 and abs(res["pose"]["y"] - sc.pose[1]) < 0.05
    lines = capsys.readouterr().out.splitlines()  # without --json: one line per landmark, then the pose
    assert lines[0] == f"{len(lmap)} landmark(s) in {tmp_path / 'v.png'}" and lines[-1].startswith("pose: x ")
    assert sorted(int(x.split()[1].rstrip(":")) for x in lines[1:-1]) == sorted(lmap)
    assert main([*args[:-2], "--json"]) == 0  # --json: the same result on stdout
    assert json.loads(capsys.readouterr().out) == res
    assert main(["landmarks", "detect", str(tmp_path / "v.png"), "--map", str(tmp_path / "map.yaml")]) == 2
    assert "--map needs --rig" in capsys.readouterr().err
