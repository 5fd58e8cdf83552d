"""Output paths are checked once, at the door of every command that writes, before any work.

Every command and output option x every way a path can be wrong: exit 2, exactly one stderr line
that names the option, no traceback, nothing written. Then the checkers of ``stereoslam._validate``
and the library writers, which turn an ``OSError`` into the same one line.
"""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

from stereoslam._validate import check_output_dir, check_output_file, writing
from stereoslam.cli.main import main
from stereoslam.errors import InputError, StereoSLAMError

ROOT = os.geteuid() == 0


def _rig(StereoRig, Camera, size):
    cam = Camera.from_intrinsics(20.0, 20.0, size[0] / 2, size[1] / 2, size)
    T_right_left = np.eye(4)
    T_right_left[0, 3] = -0.1
    return StereoRig(cam, cam, T_right_left)


@pytest.fixture
def inputs(tmp_path):
    """Tiny valid inputs under ``tmp_path/in`` (the checks come first, so they are never read)."""
    from stereoslam.camera.model import Camera, StereoRig
    from stereoslam.io.images import write_image
    from stereoslam.io.pfm import write_disparity
    from stereoslam.io.rig_yaml import write_rig

    d = tmp_path / "in"
    rng = np.random.default_rng(0)
    for name in ("left", "right"):
        write_image(d / f"{name}.png", rng.integers(0, 256, (12, 16), dtype=np.uint8))
    write_disparity(d / "disp.pfm", np.full((12, 16), 2.0, np.float32))
    write_rig(d / "rig.yaml", _rig(StereoRig, Camera, (16, 12)))
    return {k: str(d / v) for k, v in (("L", "left.png"), ("R", "right.png"), ("disp", "disp.pfm"),
                                         ("rig", "rig.yaml"), ("dir", "."))}


# (command id, argv before the output option, the option, kind of output, suffix it needs or None)
SIM = "sim:room?frames=2&size=32x24"
CASES = [
    ("disparity-out", ["disparity", "{L}", "{R}"], "--out", "file", ".pfm"),
    ("disparity-png", ["disparity", "{L}", "{R}"], "--png", "file", ".png"),
    ("eval-disparity", ["eval-disparity", "{disp}", "{disp}"], "--out", "file", None),
    ("eval-stereo", ["eval-stereo", "{dir}"], "--out", "file", ".csv"),
    ("eval-trajectory", ["eval-trajectory", "{disp}", "{disp}"], "--out", "file", ".json"),
    ("features-out", ["features", "{L}"], "--out", "file", None),
    ("features-png", ["features", "{L}"], "--png", "file", ".png"),
    ("sparse-out", ["sparse", "{L}", "{R}"], "--out", "file", None),
    ("sparse-npz", ["sparse", "{L}", "{R}"], "--npz", "file", ".npz"),
    ("sparse-png", ["sparse", "{L}", "{R}"], "--png", "file", ".png"),
    ("calibrate-out", ["calibrate", "--left", "{dir}"], "--out", "file", None),
    ("calibrate-report", ["calibrate", "--left", "{dir}", "--out", "{tmp}/ok.yaml"], "--report", "file", ".png"),
    ("rectify", ["rectify", "{L}", "{R}", "--rig", "{rig}"], "--out", "dir", None),
    ("run", ["run", "--source", SIM, "--program", "sad"], "--out", "dir", None),
    ("vo", ["vo", "--source", SIM], "--out", "dir", None),
    ("slam", ["slam", "--source", SIM], "--out", "dir", None),
    ("fastslam", ["fastslam", "--source", SIM], "--out", "dir", None),
    ("robocup", ["robocup", "{L}"], "--out", "dir", None),
    ("landmarks-make", ["landmarks", "make", "--id", "3"], "--out", "file", ".png"),
    ("landmarks-detect", ["landmarks", "detect", "{L}"], "--out", "file", None),
    ("hw-estimate", ["hw", "estimate", "--block", "sad", "--width", "16", "--height", "8"], "--out", "file", None),
    ("hw-vectors", ["hw", "vectors", "--block", "sad", "--left", "{L}", "--right", "{R}"], "--out", "dir", None),
    ("sim-room", ["sim", "room", "--frames", "2", "--size", "32x24"], "--out", "dir", None),
    ("bench-out", ["bench", "stereo", "--quick"], "--out", "file", None),
    ("bench-results", ["bench", "stereo"], "--results", "file", None),
    ("demo", ["demo", "--quick"], "--out", "dir", None),
]
BAD = ["wrong-kind", "under-a-file", "unwritable", "too-long", "bad-suffix"]


def _deny_writes_in(monkeypatch, folder):
    """Make ``folder`` unwritable: ``chmod 555``, and for root (who writes anywhere) an
    ``os.access`` that says no there, as it does for any other user."""
    folder.mkdir()
    folder.chmod(0o555)
    if ROOT:
        real = os.access

        def access(path, mode, **kw):
            if os.path.abspath(path) == str(folder) and mode & os.W_OK:
                return False
            return real(path, mode, **kw)

        monkeypatch.setattr(os, "access", access)


def _bad_path(kind, bad, tmp_path, monkeypatch, suffix):
    ext = suffix or ".json"
    if bad == "wrong-kind":  # an existing folder where a file goes, an existing file where a folder goes
        p = tmp_path / ("taken" + ext if kind == "file" else "taken")
        p.mkdir() if kind == "file" else p.write_text("x")
        return p, "is a folder; expected a file name" if kind == "file" else "is a file; expected a folder"
    if bad == "under-a-file":
        (tmp_path / "blocker").write_text("x")
        return tmp_path / "blocker" / "sub" / ("out" + ext), "which is a file, not a folder"
    if bad == "unwritable":
        _deny_writes_in(monkeypatch, tmp_path / "locked")
        return tmp_path / "locked" / ("out" + ext), "no write permission in"
    if bad == "too-long":
        return tmp_path / ("x" * 300 + ext), "a name in it is"
    return tmp_path / "out.xyz", "unknown suffix '.xyz'"


def _tree(root):
    return sorted((str(p.relative_to(root)), p.is_dir(), p.stat().st_size) for p in root.rglob("*"))


@pytest.mark.parametrize(("case", "bad"), [
    pytest.param(c, b, id=f"{c[0]}-{b}") for c in CASES for b in BAD if b != "bad-suffix" or c[4] is not None])
def test_bad_output_path_is_refused_at_the_door(case, bad, inputs, tmp_path, monkeypatch, capsys):
    _, argv, option, kind, suffix = case
    path, why = _bad_path(kind, bad, tmp_path, monkeypatch, suffix)
    before = _tree(tmp_path)
    args = [a.format(tmp=tmp_path, **inputs) for a in argv] + [option, str(path)]
    try:
        rc = main(args)
    finally:
        if (tmp_path / "locked").exists():
            (tmp_path / "locked").chmod(0o755)
    out, err = capsys.readouterr()
    assert rc == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"stereoslam: error: {option} ") and f"{str(path)[-40:]}: " in err and why in err, err
    assert out == ""
    assert _tree(tmp_path) == before  # nothing written, not even a folder


# --- the checkers ------------------------------------------------------------------------------

def test_good_paths_pass_and_come_back_as_paths(tmp_path):
    (tmp_path / "old.pfm").write_text("x")
    assert check_output_file(str(tmp_path / "old.pfm"), "--out") == tmp_path / "old.pfm"  # overwritten later
    assert check_output_file(tmp_path / "a" / "b" / "new.PFM", "--out", (".pfm",)) == tmp_path / "a/b/new.PFM"
    assert check_output_dir(tmp_path, "--out") == tmp_path
    assert check_output_dir(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # a check creates nothing


@pytest.mark.parametrize(("path", "check", "message"), [
    ("d", check_output_file, "is a folder; expected a file name"),
    ("f", check_output_dir, "is a file; expected a folder"),
    ("f/x.pfm", check_output_file, "is under {t}/f, which is a file, not a folder"),
    ("f/a/b", check_output_dir, "is under {t}/f, which is a file, not a folder"),
    ("n" * 256, check_output_file, "a name in it is 256 bytes long; this file system allows 255"),
    ("d/" + "n" * 256, check_output_dir, "a name in it is 256 bytes long; this file system allows 255"),
    ("/".join(["d" * 200] * 21), check_output_dir, "bytes long; this system allows 4095"),
    ("a\0b", check_output_file, "holds a NUL character"),
])
def test_each_problem_gets_its_one_line(tmp_path, path, check, message):
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError) as e:
        check(tmp_path / path, "--out")
    text = str(e.value)
    assert "\n" not in text and message.format(t=tmp_path) in text
    assert text.startswith("--out ")


def test_unknown_suffix_lists_the_known_ones(tmp_path):
    with pytest.raises(InputError, match=r"--png .*out\.gif: unknown suffix '\.gif'; expected one of \.png, \.jpg$"):
        check_output_file(tmp_path / "out.gif", "--png", (".png", ".jpg"))


def test_no_permission_and_read_only_file(tmp_path, monkeypatch):
    _deny_writes_in(monkeypatch, tmp_path / "locked")
    try:
        with pytest.raises(InputError, match="no write permission in .*locked$"):
            check_output_file(tmp_path / "locked" / "new" / "x.pfm", "--out")
        with pytest.raises(InputError, match="no write permission in .*locked$"):
            check_output_dir(tmp_path / "locked", "--out")
    finally:
        (tmp_path / "locked").chmod(0o755)
    ro = tmp_path / "ro.pfm"
    ro.write_text("x")
    ro.chmod(0o444)
    if ROOT:
        monkeypatch.setattr(os, "access", lambda path, mode, **kw: os.path.abspath(path) != str(ro))
    with pytest.raises(InputError, match=r"ro\.pfm: is read-only$"):
        check_output_file(ro, "--out")


def test_long_and_unprintable_paths_stay_on_one_short_line(tmp_path):
    with pytest.raises(InputError) as e:
        check_output_file(tmp_path / "/".join(["d" * 200] * 21), "--out")
    assert len(str(e.value)) < 250 and "..." in str(e.value)
    (tmp_path / "a\nb").mkdir()
    with pytest.raises(InputError) as e:
        check_output_file(tmp_path / "a\nb", "--out")
    assert "\n" not in str(e.value) and "a\\nb'" in str(e.value)


def test_writing_turns_os_errors_into_one_line(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match=r"^cannot write .*d: is a folder; expected a file name$"), \
            writing(tmp_path / "d") as p:
        p.write_text("x")
    with pytest.raises(InputError, match=r"^cannot write .*x\.pfm: .*gone: No such file or directory$"), \
            writing(tmp_path / "x.pfm"):
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(tmp_path / "gone"))
    with pytest.raises(StereoSLAMError) as e, writing(tmp_path / "x.pfm"):  # not the user's fault: exit 1
        raise OSError(errno.ENOSPC, "No space left on device")
    assert not isinstance(e.value, InputError) and e.value.exit_code == 1
    assert str(e.value) == f"cannot write {tmp_path / 'x.pfm'}: No space left on device"


# --- the writers -------------------------------------------------------------------------------

def _writers():
    from stereoslam.camera.model import Camera, StereoRig
    from stereoslam.io.disparity_file import write_disparity_file
    from stereoslam.io.features_io import FeatureCsvWriter, FeatureFrame, write_features_csv, write_features_npz
    from stereoslam.io.images import write_image
    from stereoslam.io.jsonfile import write_json
    from stereoslam.io.pfm import write_disparity, write_pfm
    from stereoslam.io.ply import PlyWriter, write_ply
    from stereoslam.io.rig_yaml import write_rig
    from stereoslam.io.tum import TumWriter, write_tum

    d = np.ones((4, 5), np.float32)
    rig = _rig(StereoRig, Camera, (5, 4))
    frame = FeatureFrame(0, 0.0, [1.0], [2.0], [0.5])
    return {
        "write_image": lambda p: write_image(p.with_suffix(".png"), np.zeros((4, 5), np.uint8)),
        "write_pfm": lambda p: write_pfm(p, d),
        "write_disparity": lambda p: write_disparity(p, d),
        "write_disparity_file npy": lambda p: write_disparity_file(p.with_suffix(".npy"), d),
        "write_disparity_file png": lambda p: write_disparity_file(p.with_suffix(".png"), d),
        "write_ply": lambda p: write_ply(p, np.zeros((2, 3))),
        "PlyWriter": lambda p: PlyWriter(p),
        "write_tum": lambda p: write_tum(p, [0.0], np.eye(4)[None]),
        "TumWriter": lambda p: TumWriter(p),
        "write_features_csv": lambda p: write_features_csv(p, frame),
        "FeatureCsvWriter": lambda p: FeatureCsvWriter(p),
        "write_features_npz": lambda p: write_features_npz(p, frame),
        "write_json": lambda p: write_json(p, {"a": 1}),
        "write_rig": lambda p: write_rig(p, rig),
        "write_rig opencv": lambda p: write_rig(p, rig, format="opencv"),
        "write_rig ros": lambda p: write_rig(p, rig, format="ros"),
    }


@pytest.mark.parametrize("writer", list(_writers()))
@pytest.mark.parametrize("bad", ["folder", "under-a-file"])
def test_writers_refuse_in_one_line(writer, bad, tmp_path, capfd):
    target = tmp_path / "out"
    if bad == "folder":
        for suffix in ("", ".png", ".npy"):
            (tmp_path / f"out{suffix}").mkdir()
        why = "is a folder; expected a file name"
    else:
        (tmp_path / "blocker").write_text("x")
        target = tmp_path / "blocker" / "out"
        why = "which is a file, not a folder"
    if writer.endswith("ros") and bad == "folder":
        target = tmp_path / "blocker"  # a ROS rig is a folder of two files: a file is in its way
        target.write_text("x")
        why = "is under"
    with pytest.raises(InputError) as e:
        _writers()[writer](target)
    assert "\n" not in str(e.value) and why in str(e.value)
    assert capfd.readouterr().err == ""  # OpenCV logs nothing of its own


def test_npz_is_written_under_its_exact_name(tmp_path):
    """``--npz`` naming a folder was written beside it as ``folder.npz``; a name without the
    suffix is now the file itself."""
    from stereoslam.io.features_io import FeatureFrame, read_features_npz, write_features_npz

    p = write_features_npz(tmp_path / "stream", FeatureFrame(3, 1.5, [1.0], [2.0], [0.5]))
    assert p == tmp_path / "stream" and p.is_file() and not (tmp_path / "stream.npz").exists()
    (back,) = read_features_npz(p)
    assert back.frame == 3 and back.timestamp == 1.5 and back.u.tolist() == [1.0]


def test_write_image_suffixes_and_channels(tmp_path):
    from stereoslam.io.images import read_image, write_image

    grey = np.arange(20, dtype=np.uint8).reshape(4, 5)
    with pytest.raises(InputError, match=r"unknown suffix '\.gif'"):
        write_image(tmp_path / "x.gif", grey)
    with pytest.raises(InputError, match=r"a \.pgm holds grey images"):
        write_image(tmp_path / "x.pgm", np.dstack([grey] * 3))
    assert not list(tmp_path.iterdir())
    back = read_image(write_image(tmp_path / "x.ppm", grey), mode="rgb")  # grey to PPM: three equal channels
    assert np.array_equal(back, np.dstack([grey] * 3))


def test_vectors_folder_is_checked_before_the_block_runs(tmp_path, monkeypatch):
    from stereoslam.hw import vectors

    (tmp_path / "f").write_text("x")
    monkeypatch.setattr(vectors, "make_block", lambda *a, **k: pytest.fail("the block ran"))
    with pytest.raises(InputError, match=r"^out_dir .*f: is a file; expected a folder$"):
        vectors.write_vectors("sad", [np.zeros((4, 5), np.uint8)] * 2, tmp_path / "f")


@pytest.mark.parametrize("run", ["vo", "fastslam", "robocup", "pipeline", "demo"])
def test_runs_check_their_folder_first(run, tmp_path):
    """Each run refuses its folder before it opens the source: the spec here does not exist."""
    from stereoslam.pipeline.runs import demo, fastslam, pipeline, robocup, vo

    (tmp_path / "f").write_text("x")
    out = tmp_path / "f"
    calls = {
        "vo": lambda: vo.run_vo_to_dir("no-such-source", None, out),
        "fastslam": lambda: fastslam.run_fastslam_to_dir("no-such-source", None, out),
        "robocup": lambda: robocup.run_robocup_to_dir(tmp_path / "none.png", None, "ball-lines", None, None, out),
        "pipeline": lambda: pipeline.run_pipeline(source="no-such-source", program="sad", out_dir=out),
        "demo": lambda: demo.run_demo(out),
    }
    name = "out" if run == "robocup" else "out_dir"
    with pytest.raises(InputError, match=rf"^{name} .*f: is a file; expected a folder$"):
        calls[run]()
