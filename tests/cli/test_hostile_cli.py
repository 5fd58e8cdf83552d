"""The CLI as a hostile user meets it, one subprocess per case (issue 21's must-show sweep).

Each case runs ``python -m stereoslam.cli.main ...`` as a separate process, so that what is checked
is what a shell sees: the exit status (2 for bad input, 1 for a run-time error, never 0 on
garbage), exactly one line on stderr naming what was expected and what came, and no Python
traceback, crash or hang. The classes: wrong types and values in options and in ``--param`` /
``--set`` / ``sim:`` values, files that lie (``--rig``, ``-c``, ``--gt``, ``--map``, colour tables,
observation CSVs, images), a rig of another size than the images, tiny images, and a few bad output
paths (``tests/cli/test_output_paths.py`` has those in depth).

A case costs about a second (the imports); the sweep stays near a minute on two cores.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.io.images import write_image
from stereoslam.io.pfm import read_disparity, write_pfm
from stereoslam.io.rig_yaml import write_rig

SIM = "sim:room?frames=2&size=64x48"

#: (id, arguments with {F} the fixture folder and {O} a fresh output folder, exit status, part of the line)
CASES = [
    # wrong types and values in options, --param, --set and sim: specs
    ("D-zero", "disparity {F}/left.png {F}/right.png -D 0", 2, "max_disparity must be greater than min_disparity"),
    ("D-huge", "disparity {F}/left.png {F}/right.png -D 99999999999999999999999", 2,
     "max_disparity must be smaller than the image width 64"),
    ("method", "disparity {F}/left.png {F}/right.png -m nope", 2, "unknown method 'nope'; known methods: sad,"),
    ("param-str", "disparity {F}/left.png {F}/right.png -m sad -p window=abc", 2,
     "window must be an odd integer in 1..31; got 'abc'"),
    ("param-even", "disparity {F}/left.png {F}/right.png -m sad -p window=4", 2, "window must be an odd integer"),
    ("param-nan", "disparity {F}/left.png {F}/right.png -m sad -p window=nan", 2, "got nan"),
    ("param-inf", "disparity {F}/left.png {F}/right.png -m sad -p window=1e400", 2, "got inf"),
    ("param-no-value", "disparity {F}/left.png {F}/right.png -m sad -p window", 2, "--param expects KEY=VALUE"),
    ("param-unknown", "disparity {F}/left.png {F}/right.png -m sad -p nosuch=3", 2,
     "unknown SADConfig field(s) nosuch"),
    ("param-tuple", "disparity {F}/left.png {F}/right.png -m sgm -p census_window=9x", 2,
     "census_window (census window) must be a pair of integers"),
    ("param-bool", "disparity {F}/left.png {F}/right.png -m sgm -p adaptive_p2=maybe", 2,
     "adaptive_p2 must be true or false; got 'maybe'"),
    ("sgbm-P2<P1", "disparity {F}/left.png {F}/right.png -m opencv-sgbm -p P1=100 -p P2=50", 2,
     "P2 must be greater than P1"),
    ("bm-prefilter", "disparity {F}/left.png {F}/right.png -m opencv-bm -p prefilter_cap=99", 2,
     "prefilter_cap must be an integer in 1..63; got 99"),
    ("roi", "disparity {F}/left.png {F}/right.png --roi 1,2,x,4", 2, "--roi expects x,y,w,h"),
    ("gt-scale-nan", "disparity {F}/left.png {F}/right.png -D 16 --gt-scale nan --gt {F}/gt.pfm", 2, "got nan"),
    ("features-max", "features {F}/left.png --max -5", 2, "--max must be >= 0; got -5"),
    ("harris-sigma", "features {F}/left.png -d harris -p sigma=1e300", 2, "sigma must be a finite number in (0, "),
    ("shi-quality", "features {F}/left.png -d shi-tomasi -p quality_level=2", 2, "quality_level must be"),
    ("sparse-min", "sparse {F}/left.png {F}/right.png --min-disparity -3", 2, "min_disparity"),
    ("sparse-candidates", "sparse {F}/left.png {F}/right.png --candidates most", 2, "candidates must be one of"),
    ("hw-D0", "hw estimate --block sad --width 64 --height 48 --max-disparity 0", 2,
     "max_disparity must be an integer >= 1; got 0"),
    ("hw-window0", "hw estimate --block sad --width 640 --height 480 --window 0", 2,
     "window must be an odd integer >= 1; got 0"),
    ("hw-window-mldp", "hw estimate --block mldp --width 640 --height 480 --window 3", 2,
     "a window applies to the blocks sad, census, harris, colour only; got one for 'mldp'"),
    ("hw-clock", "hw estimate --block sad --width 640 --height 480 --clock-mhz nan", 2, "clock_hz must be"),
    ("sim-speed", "sim room -o {O} --frames 2 --size 64x48 --speed 1e9", 2,
     "speed (m/s) must be a finite number in (0.0, 10.0]; got 1000000000.0"),
    ("sim-size0", "sim room -o {O} --frames 2 --size 0x48", 2, "size must be positive"),
    ("sim-size-huge", "sim room -o {O} --frames 2 --size 100000x48", 2, "size width must be an integer in 1..8192"),
    ("sim-rate", "sim room -o {O} --frames 2 --size 64x48 --rate inf", 2, "rate (Hz) must be a finite number"),
    ("spec-speed", "vo -s " + SIM + "&speed=1e9 -o {O}", 2, "speed (m/s) must be a finite number in (0.0, 10.0]"),
    ("spec-type", "vo -s sim:room?frames=abc -o {O}", 2, "sim spec key 'frames' needs an integer; got 'abc'"),
    ("spec-key", "vo -s sim:room?nosuch=1 -o {O}", 2, "unknown sim spec key 'nosuch'"),
    ("fastslam-sigma", "fastslam -s " + SIM + " -o {O} --pixel-sigma nan", 2, "pixel_sigma must be a finite number"),
    ("fastslam-dof", "fastslam -s " + SIM + " -o {O} --dof 4", 2, "dof (3: planar, 6: full) must be one of 3, 6"),
    ("fastslam-particles", "fastslam -s " + SIM + " -o {O} --particles 99999999999", 2,
     "n_particles must be an integer in 1..1000000"),
    ("run-program", "run -s " + SIM + " -p nope -o {O}", 2, "unknown program 'nope'"),
    ("run-set", "run -s " + SIM + " --set disparity.window=abc -o {O}", 2, "has no parameter 'window'"),
    ("run-set-form", "run -s " + SIM + " --set nodot=3 -o {O}", 2, "--set expects stage.param=value"),
    # files that lie
    ("image-text", "disparity {F}/text.png {F}/right.png", 2, "cannot read image"),
    ("image-empty", "disparity {F}/empty.png {F}/right.png", 2, "cannot read image"),
    ("image-folder", "disparity {F}/folder.png {F}/right.png", 2, "folder.png"),
    ("gt-huge-pfm", "disparity {F}/left.png {F}/right.png -D 16 --gt {F}/huge.pfm", 2, "huge.pfm is truncated"),
    ("gt-short-pfm", "eval-disparity {F}/short.pfm {F}/gt.pfm", 2, "short.pfm is truncated"),
    ("gt-text-png", "disparity {F}/left.png {F}/right.png -D 16 --gt {F}/text.png", 2, "text.png"),
    ("rig-binary", "sparse {F}/left.png {F}/right.png --rig {F}/binary.yaml", 2, "binary.yaml is a binary file"),
    ("rig-empty", "sparse {F}/left.png {F}/right.png --rig {F}/empty.yaml", 2, "empty.yaml is empty"),
    ("rig-deep", "sparse {F}/left.png {F}/right.png --rig {F}/deep.yaml", 2, "deep.yaml"),
    ("rig-nan", "sparse {F}/left.png {F}/right.png --rig {F}/nan.yaml", 2, "nan.yaml"),
    ("rig-scalar", "sparse {F}/left.png {F}/right.png --rig {F}/hello.yaml", 2, "hello.yaml: not a rig file"),
    ("toml-binary", "run -c {F}/binary.toml -o {O}", 2, "binary.toml is a binary file"),
    ("toml-types", "run -c {F}/types.toml -o {O}", 2, "types.toml: program must be a"),
    ("toml-deep", "run -c {F}/deep.toml -o {O}", 2, "deep.toml"),
    ("map-binary", "landmarks detect {F}/left.png --rig {F}/rig64.yaml --map {F}/binary.yaml", 2, "binary.yaml"),
    ("colour-table", "robocup {F}/left.png -o {O} --colour-table {F}/binary.toml", 2, "binary.toml"),
    ("observations", "fastslam -s {F}/binary.csv -o {O}", 2, "binary.csv is a binary file"),
    # a rig of another size than the images (exit 0 with wrong depths before issue 21)
    ("rig-size-vo", "vo -s " + SIM + " --rig {F}/rig640.yaml -o {O} -q", 2,
     "sim000000: the images are 64x48 but the rig (calibration) is for 640x480 images"),
    ("rig-size-fastslam", "fastslam -s " + SIM + " --rig {F}/rig640.yaml -o {O} -q", 2,
     "the images are 64x48 but the rig (calibration) is for 640x480 images"),
    ("rig-size-rectify", "rectify {F}/left.png {F}/right.png --rig {F}/rig640.yaml -o {O}", 2,
     "must be 640x480 (the rig's size); got 64x48"),
    # tiny images
    ("tiny-default", "disparity {F}/tiny.png {F}/tiny.png", 2, "max_disparity must be smaller than the image width 1"),
    ("tiny-opencv-bm", "disparity {F}/t3.png {F}/t3.png -m opencv-bm -D 2", 2,
     "method 'opencv-bm' needs images larger than block_size=9 in both directions; got 3x3"),
    ("tiny-mixed", "disparity {F}/left.png {F}/t3.png", 2, "left and right images must have the same shape"),
    # bad output paths
    ("out-folder", "disparity {F}/left.png {F}/right.png -D 16 -o {F}/folder.png", 2, "is a folder; expected a file"),
    ("out-under-file", "disparity {F}/left.png {F}/right.png -D 16 -o {F}/file/d.pfm", 2, "which is a file"),
    ("out-suffix", "disparity {F}/left.png {F}/right.png -D 16 -o {O}/d.xyz", 2, "unknown suffix '.xyz'"),
    ("out-dir-is-file", "vo -s " + SIM + " -o {F}/file", 2, "is a file; expected a folder"),
]

#: typer's own checks of option types and ranges, and unknown options or commands
USAGE_CASES = [
    ("type-int", "disparity {F}/left.png {F}/right.png -D abc", 2, "Invalid value for '--max-disparity'"),
    ("range-particles", "fastslam -s " + SIM + " -o {O} --particles 0", 2, "Invalid value for '--particles'"),
    ("range-frames", "vo -s " + SIM + " -o {O} -n 0", 2, "Invalid value for '--max-frames'"),
    ("unknown-option", "features {F}/left.png --nosuch", 2, "No such option: --nosuch"),
    ("missing-argument", "disparity", 2, "Missing argument"),
]

@pytest.fixture(scope="module")
def fx(tmp_path_factory) -> Path:
    """The files of the sweep: a 64x48 pair, tiny images, rigs, and files that lie."""
    d = tmp_path_factory.mktemp("hostile")
    rng = np.random.default_rng(21)
    right = rng.integers(0, 256, (48, 64), dtype=np.uint8)
    write_image(d / "left.png", np.roll(right, 4, axis=1))
    write_image(d / "right.png", right)
    write_image(d / "tiny.png", np.zeros((1, 1), np.uint8))
    write_image(d / "t3.png", rng.integers(0, 256, (3, 3), dtype=np.uint8))
    write_image(d / "t2x40.png", rng.integers(0, 256, (2, 40), dtype=np.uint8))
    (d / "text.png").write_bytes(b"this is not a png\n")
    (d / "empty.png").write_bytes(b"")
    (d / "folder.png").mkdir()
    write_rig(d / "rig640.yaml", StereoRig.from_rectified(500.0, 319.5, 239.5, 0.1, (640, 480)))
    write_rig(d / "rig64.yaml", StereoRig.from_rectified(50.0, 31.5, 23.5, 0.1, (64, 48)))
    (d / "empty.yaml").write_bytes(b"")
    (d / "binary.yaml").write_bytes(bytes(range(256)) * 4)
    (d / "hello.yaml").write_text("hello\n")
    (d / "nan.yaml").write_text("%YAML:1.0\nimage_width: .nan\nimage_height: 480\n")
    (d / "deep.yaml").write_text("[" * 5000 + "]" * 5000)
    (d / "binary.toml").write_bytes(b"\xff\xfe" + bytes(range(200)))
    (d / "types.toml").write_text("program = 5\nmax_frames = true\n")
    (d / "deep.toml").write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")
    write_pfm(d / "gt.pfm", np.zeros((48, 64), np.float32))
    (d / "huge.pfm").write_bytes(b"Pf\n100000000 100000000\n-1.0\n" + b"\0" * 16)
    (d / "short.pfm").write_bytes(b"Pf\n64 48\n-1.0\n" + b"\0" * 100)
    (d / "binary.csv").write_bytes(bytes(range(256)))
    (d / "file").write_text("a file, not a folder\n")
    return d


def run_cli(args: str, fx: Path, out: Path) -> subprocess.CompletedProcess:
    argv = [a.replace("{F}", str(fx)).replace("{O}", str(out)) for a in shlex.split(args)]
    env = dict(os.environ, COLUMNS="200", PYTHONWARNINGS="default")
    return subprocess.run([sys.executable, "-m", "stereoslam.cli.main", *argv], capture_output=True, text=True,
                          timeout=240, env=env, cwd=out.parent)


def _check_refusal(proc: subprocess.CompletedProcess, rc: int, part: str) -> None:
    err = proc.stderr
    assert "Traceback" not in err, err
    assert proc.returncode == rc, (proc.returncode, err)
    lines = err.splitlines()
    assert len(lines) == 1, f"{len(lines)} stderr lines: {err!r}"
    assert part in lines[0], lines[0]


@pytest.mark.parametrize("args, rc, part", [pytest.param(*c[1:], id=c[0]) for c in CASES])
def test_bad_input_gets_one_line_and_its_exit_status(args, rc, part, fx, tmp_path):
    proc = run_cli(args, fx, tmp_path / "out")
    _check_refusal(proc, rc, part)
    assert proc.stderr.startswith("stereoslam: error: ")


@pytest.mark.parametrize("args, rc, part", [pytest.param(*c[1:], id=c[0])
                                            for c in USAGE_CASES])
def test_usage_errors_get_one_line_and_exit_2(args, rc, part, fx, tmp_path):
    _check_refusal(run_cli(args, fx, tmp_path / "out"), rc, part)


def test_usage_errors_exit_2_without_a_traceback(fx, tmp_path):
    # what holds already, while the one-line form above is pending
    for _, args, rc, part in USAGE_CASES[:2]:
        proc = run_cli(args, fx, tmp_path / "out")
        assert proc.returncode == rc and "Traceback" not in proc.stderr and part in proc.stderr


@pytest.mark.parametrize("args, shape", [
    pytest.param("disparity {F}/t3.png {F}/t3.png -m opencv-sgbm --min-disparity -2 -D 2 -o {O}/d.pfm", (3, 3),
                 id="opencv-sgbm-3x3"),  # killed the process with SIGSEGV before issue 21
    pytest.param("disparity {F}/t2x40.png {F}/t2x40.png -m sgm -D 16 -o {O}/d.pfm", (2, 40), id="sgm-2x40"),
])
def test_tiny_images_that_can_be_matched_give_a_valid_map(args, shape, fx, tmp_path):
    out = tmp_path / "out"
    proc = run_cli(args, fx, out)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    d = read_disparity(out / "d.pfm")
    lo, hi = (-2, 2) if shape == (3, 3) else (0, 16)
    assert d.shape == shape and np.all(np.isnan(d) | ((d >= lo) & (d < hi)))


def test_a_one_pixel_image_gives_an_empty_corner_list(fx, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("features {F}/tiny.png -d harris -o {O}/f.csv", fx, out)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    rows = (out / "f.csv").read_text().splitlines()
    assert rows == ["frame,timestamp,u,v,score"]
