"""Hostile API calls: every bad value gets a ``stereoslam.errors`` exception with a one-line message.

Issue 21's promise for the library: strings, NaN, inf, None, bools, arrays, objects and huge
integers where a config value belongs, and empty, tiny or wrongly typed images where an image
belongs, never reach ``int()``, a comparison, numpy, numba or OpenCV unchecked; what comes out is a
:class:`~stereoslam.errors.StereoSLAMError` (never ``ValueError``/``TypeError``/``OverflowError``,
never a crash) whose message is one line.

OpenCV's matchers run in a child process here: before the fix, ``opencv-sgbm`` on a 3x3 pair with
``[-2, 2)`` killed the process with SIGSEGV, which would take pytest down with it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.errors import StereoSLAMError
from stereoslam.features.detect import DETECTORS, detect_corners
from stereoslam.features.types import Features
from stereoslam.sim.paths import MAX_SPEED, make_path
from stereoslam.sim.source import SimSpec, parse_sim_spec
from stereoslam.slam.direct.config import DepthConfig, TrackerConfig, VOConfig
from stereoslam.slam.fastslam.filter import FastSLAMConfig
from stereoslam.stereo import compute_disparity
from stereoslam.stereo.methods import MATCHERS
from stereoslam.stereo.sparse import SparseStereoConfig, match_sparse
from stereoslam.types import StereoPair

HUGE = 10**30 + 1  # odd, so that it fails the range of a window size, not its parity
NAN = float("nan")


def refusal(call) -> str:
    """Run ``call``; return the one-line message of the ``StereoSLAMError`` it must raise."""
    with pytest.raises(StereoSLAMError) as info:
        call()
    msg = str(info.value)
    assert msg and "\n" not in msg, f"not one line: {msg!r}"
    return msg


# --- every field of every config ----------------------------------------------------------------

CONFIGS = [spec.config for spec in MATCHERS.values()] + [entry[0] for entry in DETECTORS.values()] + [
    SparseStereoConfig, FastSLAMConfig, TrackerConfig, DepthConfig, VOConfig, SimSpec]

#: values no field of the kind accepts (None is added for fields that are not optional)
BAD = {
    "int": ["7", 2.5, NAN, math.inf, True, np.bool_(True), [3], np.array([1, 3]), object(), 1j, HUGE, -HUGE],
    "float": ["1.0", NAN, np.float64("nan"), math.inf, -math.inf, True, [1.0], np.array([1.0, 2.0]),
              object(), 1j, 10**400],
    "str": ["no-such-choice", 5, NAN, ["sad"], np.array(["none", "cost"]), b"none"],
    "bool": [1, 0, "yes", NAN, [True], np.array([True, False])],
    "tuple": ["9x7", 5, (NAN, 1), ("a", "b"), (math.inf, math.inf), {}],
    "config": ["x", 5, {}],
}


def _kind(annotation: str) -> tuple[str, bool]:
    base = annotation.replace(" | None", "")
    kind = "tuple" if base.startswith("tuple") else "config" if base.endswith("Config") else base
    return kind, "None" in annotation


FIELDS = [(cls, f.name, *_kind(f.type)) for cls in CONFIGS for f in dataclasses.fields(cls)]


@pytest.mark.parametrize("cls, name, kind, optional", FIELDS,
                         ids=[f"{c.__name__}.{n}" for c, n, _, _ in FIELDS])
def test_every_config_field_refuses_values_of_the_wrong_kind(cls, name, kind, optional):
    values = BAD[kind] + ([] if optional else [None])
    accepted, other = [], []
    for value in values:
        try:
            cls(**{name: value})
            accepted.append(value)
        except StereoSLAMError as exc:
            assert "\n" not in str(exc), f"{cls.__name__}.{name}={value!r}: not one line: {exc}"
        except Exception as exc:  # noqa: BLE001 - the point: nothing outside stereoslam.errors
            other.append(f"{value!r}: {type(exc).__name__}: {exc}")
    assert not other, other
    assert not accepted, f"{cls.__name__}.{name} accepted {accepted!r}"


def test_a_config_message_names_the_field_the_value_and_the_range():
    assert refusal(lambda: MATCHERS["sad"].config(window="9")) == \
        "window must be an odd integer in 1..31; got '9'"
    assert refusal(lambda: FastSLAMConfig(n_particles=HUGE)).startswith("n_particles must be an integer in 1..")
    msg = refusal(lambda: MATCHERS["sad"].config(lr_check=np.arange(12).reshape(3, 4)))
    assert msg.startswith("lr_check must be one of 'none', 'cost', 'second-pass'; got array([[ 0, 1, 2, 3],")


@pytest.mark.parametrize("key, value, bound", [
    ("speed", 1e9, f"{MAX_SPEED}"), ("rate", 1e6, "1000.0"), ("frames", 10**7, "1000000"),
    ("size", (100_000, 10), "8192"), ("rounds", 1e6, "1000.0"), ("noise", 1000.0, "255.0"),
    ("exposure", 50.0, "2.0"), ("gain", 1e3, "10.0"), ("baseline", 100.0, "2.0"), ("odom_noise", 5.0, "1.0"),
    ("odom_bias_v", -1e9, "-10.0"), ("odom_bias_w", 1e9, "10.0"), ("blur", 100.0, "8.0"), ("supersample", 64, "8"),
    ("seed", -1, "0"),
])
def test_absurd_sim_spec_values_are_refused_with_the_field_and_its_bound(key, value, bound):
    msg = refusal(lambda: SimSpec(**{key: value}))
    assert msg.startswith(key) and bound in msg, msg


def test_absurd_values_in_a_sim_spec_string_and_a_path():
    assert refusal(lambda: parse_sim_spec("sim:room?speed=1e9")) == \
        "speed (m/s) must be a finite number in (0.0, 10.0]; got 1000000000.0"
    assert refusal(lambda: parse_sim_spec("sim:room?frames=1e999")) == \
        "sim spec key 'frames' needs an integer; got '1e999'"
    assert refusal(lambda: make_path(rate_hz="10")) == "rate_hz must be a number in (0, 1000.0]; got '10'"
    assert "speed (m/s)" in refusal(lambda: make_path(speed=NAN))
    assert "frames; at most 1000000" in refusal(lambda: make_path(rounds=999.0, rate_hz=1000.0))
    assert "room_size" in refusal(lambda: make_path(room_size=(10**400, 4)))


# --- images and arguments of the dense matchers ---------------------------------------------------

RNG = np.random.default_rng(21)
IMG = RNG.integers(0, 256, (24, 40), dtype=np.uint8)

BAD_IMAGES = {
    "empty": np.zeros((0, 0), np.uint8),
    "empty rows": np.zeros((0, 40), np.uint8),
    "float without scale": IMG.astype(np.float32),
    "bool": IMG > 128,
    "complex": IMG.astype(np.complex64),
    "strings": np.full((24, 40), "a"),
    "objects": np.full((24, 40), None, dtype=object),
    "ragged list": [[1, 2, 3], [4, 5]],
    "1-D": IMG[0],
    "4 channels": np.zeros((24, 40, 4), np.uint8),
    "4-D": np.zeros((1, 24, 40, 1), np.uint8),
    "None": None,
    "a string": "left.png",
}

NATIVE = [m for m, spec in MATCHERS.items() if not spec.external]
OPENCV = [m for m, spec in MATCHERS.items() if spec.external]


@pytest.mark.parametrize("what", list(BAD_IMAGES))
@pytest.mark.parametrize("method", list(MATCHERS))
def test_compute_disparity_refuses_bad_images_for_every_method(method, what):
    bad = BAD_IMAGES[what]
    refusal(lambda: compute_disparity(bad, IMG, method, 0, 16))
    refusal(lambda: compute_disparity(IMG, bad, method, 0, 16))


@pytest.mark.parametrize("kwargs", [
    dict(min_disparity="0"), dict(min_disparity=None), dict(min_disparity=NAN), dict(max_disparity=math.inf),
    dict(max_disparity=16.5), dict(max_disparity=True), dict(max_disparity=np.array([16])),
    dict(max_disparity=HUGE), dict(min_disparity=-HUGE), dict(min_disparity=8, max_disparity=8),
    dict(max_disparity=40), dict(min_disparity=-40), dict(method=5), dict(method=None), dict(method=["sad"]),
    dict(method="nope"), dict(scale="x"), dict(scale=NAN), dict(scale=-1.0), dict(roi="x"), dict(roi=(0, 0, -1, 5)),
    dict(roi=(NAN, 0, 5, 5)), dict(roi=(0, 0, 100, 5)), dict(window="9"), dict(window=HUGE), dict(no_such_field=1),
    dict(config="SADConfig"), dict(config=MATCHERS["sgm"].config()),
], ids=lambda kw: ",".join(f"{k}={v!r}"[:30] for k, v in kw.items()))
def test_compute_disparity_refuses_bad_arguments(kwargs):
    kw = dict(method="sad", min_disparity=0, max_disparity=16) | kwargs
    refusal(lambda: compute_disparity(IMG, IMG.astype(np.float32) if "scale" in kwargs else IMG, **kw))


def test_float_images_with_nan_are_refused_even_with_a_scale():
    img = IMG.astype(np.float32)
    img[3, 4] = np.nan
    assert "NaN or inf" in refusal(lambda: compute_disparity(img, img, "sad", 0, 16, scale=1.0))


TINY = [(1, 2), (2, 2), (3, 3), (1, 40), (40, 2), (5, 5), (3, 17)]
RANGES = [(0, 1), (-1, 1), (-2, 2), (0, 2), (-1, 0)]


def _tiny_cases(methods):
    return [(m, h, w, lo, hi) for m in methods for h, w in TINY for lo, hi in RANGES if hi < w and -lo < w]


@pytest.mark.parametrize("method", NATIVE)
def test_native_matchers_on_tiny_images_give_a_map_or_an_error(method):
    for _, h, w, lo, hi in _tiny_cases([method]):
        left = RNG.integers(0, 256, (h, w), dtype=np.uint8)
        try:
            d = compute_disparity(left, left, method, lo, hi)
        except StereoSLAMError as exc:
            assert "\n" not in str(exc)
            continue
        assert d.shape == (h, w) and d.dtype == np.float32, (method, h, w, lo, hi)
        ok = np.isnan(d) | ((d >= lo - 1) & (d <= hi))  # subpixel may leave the range by < 1 px
        assert ok.all(), (method, h, w, lo, hi, d)


_OPENCV_CHILD = textwrap.dedent("""
    import json, sys
    import numpy as np
    from stereoslam.errors import StereoSLAMError
    from stereoslam.stereo import compute_disparity
    rng = np.random.default_rng(5)
    for method, h, w, lo, hi, params in json.loads(sys.stdin.read()):
        print(json.dumps([method, h, w, lo, hi, params]), flush=True)  # the last line names a crash
        left = rng.integers(0, 256, (h, w), dtype=np.uint8)
        try:
            d = compute_disparity(left, np.roll(left, -1, axis=1), method, lo, hi, **params)
            ok = np.isnan(d) | ((d >= lo) & (d < hi))
            out = ["map", list(d.shape), d.dtype.name, bool(ok.all())]
        except StereoSLAMError as exc:
            out = ["error", str(exc)]
        except Exception as exc:
            out = ["other", f"{type(exc).__name__}: {exc}"]
        print(json.dumps(out), flush=True)
""")


def _run_opencv(cases) -> list:
    """The cases in a child process (a crash is reported, not suffered); one result per case."""
    proc = subprocess.run([sys.executable, "-c", _OPENCV_CHILD], input=json.dumps(cases), capture_output=True,
                          text=True, timeout=300)
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, f"child died (rc {proc.returncode}) at {lines[-1] if lines else '?'}: " \
                                 f"{proc.stderr[-500:]}"
    return [json.loads(line) for line in lines[1::2]]


def test_opencv_sgbm_on_a_3x3_pair_with_a_negative_range_no_longer_crashes():
    # the case of the issue, in every OpenCV mode: it killed the process with SIGSEGV (3-way mode)
    cases = [["opencv-sgbm", 3, 3, -2, 2, {"mode": mode}] for mode in ("3way", "sgbm", "hh", "hh4")]
    for out in _run_opencv(cases):
        assert out == ["map", [3, 3], "float32", True]


def test_opencv_matchers_on_tiny_images_give_a_map_in_range_or_a_one_line_error():
    cases = [[m, h, w, lo, hi, {}] for m, h, w, lo, hi in _tiny_cases(OPENCV)]
    cases += [["opencv-sgbm", h, w, lo, hi, {"mode": mode, "block_size": bs}]
              for h, w in TINY for lo, hi in RANGES if hi < w and -lo < w for mode in ("3way", "hh") for bs in (1, 31)]
    cases += [["opencv-bm", 9, 40, 0, 16, {"block_size": 9}], ["opencv-bm", 10, 40, 0, 16, {"block_size": 9}]]
    results = _run_opencv(cases)
    assert len(results) == len(cases)
    for case, out in zip(cases, results, strict=True):
        assert out[0] in ("map", "error"), (case, out)
        if out[0] == "map":
            assert out[1:] == [case[1:3], "float32", True], (case, out)
        else:
            assert "\n" not in out[1], (case, out)
    by_case = {json.dumps(c): o for c, o in zip(cases, results, strict=True)}
    # StereoBM needs the image larger than its block in both directions: refused, never cv2.error
    assert by_case[json.dumps(["opencv-bm", 9, 40, 0, 16, {"block_size": 9}])] == [
        "error", "method 'opencv-bm' needs images larger than block_size=9 in both directions; got 40x9 "
                 "(use a smaller block_size or another method)"]
    assert by_case[json.dumps(["opencv-bm", 10, 40, 0, 16, {"block_size": 9}])][0] == "map"


def test_opencv_parameters_outside_opencvs_ranges_are_config_errors():
    bm, sgbm = MATCHERS["opencv-bm"].config, MATCHERS["opencv-sgbm"].config
    assert refusal(lambda: bm(prefilter_cap=64)) == "prefilter_cap must be an integer in 1..63; got 64"
    assert refusal(lambda: bm(block_size=3)) == "block_size must be an odd integer in 5..255; got 3"
    assert refusal(lambda: sgbm(P1=100, P2=50)).startswith("P2 must be greater than P1; got P1=100 and P2=50")
    assert refusal(lambda: sgbm(P2=10)).startswith("P2 must be greater than P1; got P1=200 and P2=10")
    assert "cv_speckle_range" in refusal(lambda: sgbm(cv_speckle_range=2**31 // 16))


# --- corner detectors and the sparse matcher -------------------------------------------------------

@pytest.mark.parametrize("what", list(BAD_IMAGES))
@pytest.mark.parametrize("detector", list(DETECTORS))
def test_detect_corners_refuses_bad_images(detector, what):
    refusal(lambda: detect_corners(BAD_IMAGES[what], detector))


@pytest.mark.parametrize("kwargs", [
    dict(detector="nope"), dict(detector=None), dict(detector=["harris"]), dict(max_corners="5"),
    dict(max_corners=-1), dict(max_corners=2.5), dict(max_corners=HUGE), dict(max_corners=np.array([5])),
    dict(sigma="1"), dict(no_such_field=3), dict(config=SparseStereoConfig()),
], ids=lambda kw: ",".join(f"{k}={v!r}"[:30] for k, v in kw.items()))
def test_detect_corners_refuses_bad_arguments(kwargs):
    kw = dict(detector="harris") | kwargs
    refusal(lambda: detect_corners(IMG, **kw))


@pytest.mark.parametrize("detector", list(DETECTORS))
def test_detectors_on_tiny_images_give_features_or_an_error(detector):
    for h, w in [(1, 1), (1, 2), (2, 2), (3, 3), (1, 40), (40, 1), (5, 5)]:
        img = RNG.integers(0, 256, (h, w), dtype=np.uint8)
        try:
            f = detect_corners(img, detector)
        except StereoSLAMError as exc:
            assert "\n" not in str(exc)
            continue
        assert isinstance(f, Features)
        assert np.all((f.uv >= 0) & (f.uv <= [w - 1, h - 1])), (detector, h, w)


@pytest.mark.parametrize("kwargs", [
    dict(left=BAD_IMAGES["float without scale"]), dict(right=BAD_IMAGES["empty"]), dict(left=BAD_IMAGES["ragged list"]),
    dict(right=IMG[:, :30]), dict(min_disparity=-1), dict(min_disparity="0"), dict(max_disparity=NAN),
    dict(max_disparity=HUGE), dict(max_disparity=40), dict(min_disparity=4, max_disparity=4),
    dict(config="strict"), dict(config=FastSLAMConfig()), dict(features_left="corners"),
    dict(features_left=Features(uv=np.array([[1e6, 3.0]], np.float32), score=np.ones(1, np.float32))),
    dict(detector="nope"), dict(max_corners="many"),
], ids=lambda kw: ",".join(f"{k}={v!r}"[:30] for k, v in kw.items()))
def test_match_sparse_refuses_bad_arguments(kwargs):
    kw = dict(left=IMG, right=IMG, min_disparity=0, max_disparity=16) | kwargs
    refusal(lambda: match_sparse(**kw))


def test_match_sparse_on_tiny_images_gives_matches_or_an_error():
    for h, w in [(1, 2), (2, 2), (3, 3), (1, 40), (9, 9)]:
        img = RNG.integers(0, 256, (h, w), dtype=np.uint8)
        try:
            m = match_sparse(img, img, min_disparity=0, max_disparity=1)
        except StereoSLAMError as exc:
            assert "\n" not in str(exc)
            continue
        assert len(m) <= m.n_points


# --- a pair and its rig ----------------------------------------------------------------------------

def test_a_rig_of_another_size_than_the_images_is_refused_naming_both_sizes():
    rig = StereoRig.from_rectified(500.0, 319.5, 239.5, 0.1, (640, 480))
    small = np.zeros((48, 64), np.uint8)
    assert refusal(lambda: StereoPair(small, small, 0.0, rig, name="f7")) == (
        "f7: the images are 64x48 but the rig (calibration) is for 640x480 images; use the calibration of this "
        "camera and resolution")
    pair = StereoPair(small, small)
    refusal(lambda: setattr(pair, "rig", rig))  # a source putting its calibration on a built pair
    assert pair.rig is None
    assert "rig must be a StereoRig; got str" in refusal(lambda: StereoPair(small, small, 0.0, "rig.yaml"))
    big = np.zeros((480, 640), np.uint8)
    assert StereoPair(big, big, 0.0, rig).rig is rig
