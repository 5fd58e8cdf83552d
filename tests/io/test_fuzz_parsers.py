"""Every parser, given arbitrary bytes or a valid file with a lie in it, either returns a valid
result or raises the one error of its kind (``DatasetError`` for data files, ``ConfigError`` for
configs) whose message is one line naming the file; never a traceback of anything else.

Each test feeds ``st.binary()`` and structured near-valid mutations of a valid file (a byte
flipped, the file cut, a number replaced by NaN, inf, a huge value, a word or a YAML tag, a line
dropped or doubled), so that the checks deep inside the parser are reached too. ``derandomize``
keeps CI deterministic. Files go to ``tempfile`` folders: hypothesis runs many examples per test.
"""

from __future__ import annotations

import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stereoslam.camera.model import StereoRig
from stereoslam.errors import ConfigError, DatasetError, DatasetWarning, StereoSLAMError
from stereoslam.io.images import write_image

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# what a lying file puts where a number belongs
_NASTY = [b"nan", b"inf", b"-inf", b".nan", b".inf", b"-1", b"0", b"1e309", b"1e-320", b"1e300", b"-1.0e+300",
          b"1.0e-300", b"99999999999999999999999", b"abc", b"", b"true", b"1.5", b"[1, 2]", b"{a: 1}",
          b"!!python/object/apply:os.system ['true']", b"\xff\xfe", b"\x00", b"[[[[[[[[[[[[[[[[[[[[", b"-0",
          b"0x10", b"1_000", b"'7'", b'"x"', b",", b"=", b":", b"#"]
_NUMBER = re.compile(rb"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


@st.composite
def lies(draw, valid: bytes):
    """``valid`` with one to three mutations."""
    data = valid
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["number", "number", "number", "flip", "cut", "insert", "drop", "double"]))
        numbers = list(_NUMBER.finditer(data))
        if kind == "number" and numbers:
            m = numbers[draw(st.integers(0, len(numbers) - 1))]
            data = data[:m.start()] + draw(st.sampled_from(_NASTY)) + data[m.end():]
        elif kind == "flip" and data:
            i = draw(st.integers(0, len(data) - 1))
            data = data[:i] + bytes([data[i] ^ (1 << draw(st.integers(0, 7)))]) + data[i + 1:]
        elif kind == "cut":
            data = data[:draw(st.integers(0, len(data)))]
        elif kind == "insert":
            i = draw(st.integers(0, len(data)))
            data = data[:i] + draw(st.sampled_from(_NASTY) | st.binary(max_size=8)) + data[i:]
        elif kind in ("drop", "double"):
            lines = data.splitlines(keepends=True)
            if lines:
                i = draw(st.integers(0, len(lines) - 1))
                lines[i:i + 1] = [] if kind == "drop" else [lines[i], lines[i]]
                data = b"".join(lines)
    return data


def files(valid: bytes):
    """Arbitrary bytes, or ``valid`` with lies in it (mostly: they reach further)."""
    return st.one_of(st.binary(max_size=300), lies(valid), lies(valid))


def expect(parse, path: Path, error=DatasetError, names=None):
    """``parse(path)``; its result, or None when it raised ``error`` with one line naming
    ``names`` (default: the file's folder). Anything else fails the example."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning on garbage is a defect too
        warnings.simplefilter("ignore", DatasetWarning)  # documented defaults (KITTI's 10 Hz)
        warnings.filterwarnings("ignore", message=".*read as metres")  # a millimetre-sized baseline
        try:
            return parse(path)
        except StereoSLAMError as exc:
            msg = str(exc)
            assert isinstance(exc, error), f"{type(exc).__name__} instead of {error.__name__}: {msg}"
            assert msg and "\n" not in msg, repr(msg)
            assert str(names or path.parent) in msg, msg
            return None


def _bytes_of(write) -> bytes:
    with tempfile.TemporaryDirectory() as d:
        return Path(write(Path(d))).read_bytes()


def _img(seed, shape=(24, 40)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def _check_rig(rig):
    assert isinstance(rig, StereoRig) and rig.baseline > 0
    assert np.all(np.isfinite(rig.T_right_left)) and min(rig.size) >= 1


# ------------------------------------------------------------------------------------ rig files

def _raw_rig():
    from stereoslam.sim.chessboard import synthetic_rig

    return synthetic_rig()  # 640x480, distortion, a few degrees of rotation


def _rig_file(d: Path, fmt: str, suffix: str):
    from stereoslam.io.rig_yaml import write_rig

    return write_rig(d / f"r{suffix}", _raw_rig(), format=fmt)


_RIG_FORMATS = (("stereoslam", ".yaml"), ("opencv", ".yaml"), ("opencv", ".xml"), ("opencv", ".json"))
_RIG_FILES = {(fmt, suffix): _bytes_of(lambda d, fmt=fmt, suffix=suffix: _rig_file(d, fmt, suffix))
              for fmt, suffix in _RIG_FORMATS}


@pytest.mark.parametrize("fmt, suffix", list(_RIG_FILES))
@FUZZ
@given(data=st.data())
def test_rig_files_that_lie(fmt, suffix, data):
    from stereoslam.io.rig_yaml import read_rig

    raw = data.draw(files(_RIG_FILES[fmt, suffix]))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"rig{suffix}"
        p.write_bytes(raw)
        rig = expect(read_rig, p)
        if rig is not None:
            _check_rig(rig)


def _ros_pair(d: Path):
    from stereoslam.io.rig_yaml import write_rig

    return write_rig(d / "pair", _raw_rig(), format="ros")


_ROS_LEFT = _bytes_of(lambda d: _ros_pair(d) / "left.yaml")


@FUZZ
@given(raw=files(_ROS_LEFT))
def test_ros_camera_info_pair_that_lies(raw):
    from stereoslam.io.rig_yaml import read_rig

    with tempfile.TemporaryDirectory() as d:
        folder = _ros_pair(Path(d))
        (folder / "left.yaml").write_bytes(raw)
        rig = expect(read_rig, folder)
        if rig is not None:
            _check_rig(rig)


def test_yaml_tags_are_one_line_naming_file_and_tag(tmp_path):
    from stereoslam.io.rig_yaml import read_rig

    p = tmp_path / "evil.yaml"
    p.write_text("M1: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nD1: !!python/object/apply:os.system\n  - echo pwned\n"
                 "  - more\nM2: [1, 0, 0]\n")
    with pytest.raises(DatasetError) as err:
        read_rig(p)
    assert str(err.value) == (f"{p}:2: YAML tag '!!python/object/apply:os.system' is not allowed; "
                              "expected plain YAML (maps, lists, numbers, strings)")
    p.write_text("%YAML:1.0\nK1: !!opencv-matrix\n  rows: 1\n  cols: 1\n  dt: d\n  data: [1]\nx: !custom 3\n")
    with pytest.raises(DatasetError, match=rf"^{re.escape(str(p))}:7: YAML tag '!custom' is not allowed"):
        read_rig(p)


def test_deep_nesting_huge_matrices_and_alias_bombs_are_one_line(tmp_path):
    from stereoslam.io.rig_yaml import read_rig

    rest = "image_width: 8\nimage_height: 8\nR: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nT: [-1, 0, 0]\nD1: [0]\nK2: [1]\nD2: [0]\n"
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    cases = {"deep.yaml": ("K1: " + "[" * 100_000 + "]" * 100_000 + "\n", "Too many nested collections"),
             "deep.json": ('{"K1": ' + "[" * 100_000 + "]" * 100_000 + "}", "Too many nested collections"),
             "huge.yaml": ("%YAML:1.0\nK1: !!opencv-matrix\n  rows: 1000000000\n  cols: 1000000000\n  dt: d\n"
                           "  data: [1]\n" + rest, "K1.rows must be an integer in [1, 1024]; got 1000000000"),
             "bomb.yaml": (bomb + "K1: *i\n" + rest, "K1 holds more than 1024 values; expected a calibration matrix"),
             "loop.yaml": ("K1: &a [*a, 1]\n" + rest, "K1 holds more than 1024 values")}  # a list holding itself
    for name, (text, msg) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(DatasetError) as err:
            read_rig(tmp_path / name)
        assert str(err.value).startswith(str(tmp_path / name)) and msg in str(err.value)
        assert "\n" not in str(err.value)


# ---------------------------------------------------------------------------------- PFM files

def _pfm(d: Path, shape, little):
    from stereoslam.io.pfm import write_pfm

    return write_pfm(d / "a.pfm", np.arange(np.prod(shape), dtype=np.float32).reshape(shape), little_endian=little)


_PFMS = [_bytes_of(lambda d, s=s, e=e: _pfm(d, s, e)) for s, e in (((3, 4), True), ((2, 3, 3), False))]


@FUZZ
@given(raw=st.sampled_from(_PFMS).flatmap(files))
def test_pfm_files_that_lie(raw):
    from stereoslam.io.pfm import read_pfm

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "a.pfm"
        p.write_bytes(raw)
        out = expect(read_pfm, p)
        if out is not None:
            assert out.dtype == np.float32 and out.ndim in (2, 3) and out.size >= 1


def test_pfm_header_claiming_a_huge_size_is_refused_before_allocating(tmp_path):
    from stereoslam.io.pfm import read_pfm

    (tmp_path / "big.pfm").write_bytes(b"Pf\n1000000000 1000000000\n-1.0\n" + bytes(64))
    with pytest.raises(DatasetError, match=r"big\.pfm is truncated: the header says 1000000000x1000000000x1 .* "
                                           r"but 64 bytes follow it"):
        read_pfm(tmp_path / "big.pfm")
    (tmp_path / "nan.pfm").write_bytes(b"Pf\n1 1\nnan\n" + bytes(4))
    with pytest.raises(DatasetError, match=r"nan\.pfm: malformed PFM header: .*scale b'nan' \(must be a finite"):
        read_pfm(tmp_path / "nan.pfm")


# ------------------------------------------------------------------------- dataset folders

@pytest.fixture(scope="module")
def kitti(tmp_path_factory):
    seq = tmp_path_factory.mktemp("kitti") / "sequences" / "00"
    for cam in ("image_0", "image_1"):
        for i in range(2):
            write_image(seq / cam / f"{i:06d}.png", _img(10 * i + (cam == "image_1")))
    f, B = 718.856, 0.54
    P0 = [f, 0, 607.19, 0, 0, f, 185.2, 0, 0, 0, 1, 0]
    P1 = [f, 0, 607.19, -B * f, 0, f, 185.2, 0, 0, 0, 1, 0]
    calib = "".join(f"P{k}: " + " ".join(f"{v:.12e}" for v in P) + "\n" for k, P in enumerate([P0, P1, P0, P1]))
    return seq, {"calib.txt": calib.encode(), "times.txt": b"0.000000e+00\n1.000000e-01\n"}


@pytest.mark.parametrize("name", ["calib.txt", "times.txt"])
@FUZZ
@given(data=st.data())
def test_kitti_calib_and_times_that_lie(kitti, name, data):
    from stereoslam.io.kitti import KittiSource

    seq, valid = kitti
    for n, raw in valid.items():
        (seq / n).write_bytes(data.draw(files(raw)) if n == name else raw)
    src = expect(KittiSource, seq, names=seq)
    if src is not None:
        _check_rig(src.rig)
        assert len(src) == 2 and np.all(np.diff(src.timestamps) > 0)


def test_kitti_times_with_two_columns_names_the_line(kitti):
    from stereoslam.io.kitti import KittiSource

    seq, valid = kitti
    (seq / "calib.txt").write_bytes(valid["calib.txt"])
    (seq / "times.txt").write_text("0.0 1\n0.1 2\n")
    with pytest.raises(DatasetError, match=rf"^{re.escape(str(seq))}/times\.txt:1: expected one time \(seconds\) "
                                           "a line; got 2 columns"):
        KittiSource(seq)
    (seq / "times.txt").write_bytes(valid["times.txt"])


@pytest.fixture(scope="module")
def euroc(tmp_path_factory):
    mav = tmp_path_factory.mktemp("euroc") / "mav0"
    t0 = 1403636579763555584
    valid = {}
    for cam, tx in (("cam0", 0.0), ("cam1", 0.11)):
        lines = ["#timestamp [ns],filename"]
        for i in range(2):
            ts = t0 + i * 50_000_000
            write_image(mav / cam / "data" / f"{ts}.png", _img(i + (cam == "cam1") * 100, (48, 75)))
            lines.append(f"{ts},{ts}.png")
        valid[f"{cam}/data.csv"] = ("\n".join(lines) + "\n").encode()
        T = np.eye(4)
        T[0, 3] = tx
        valid[f"{cam}/sensor.yaml"] = (
            "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: ["
            + ", ".join(str(v) for v in T.ravel()) + "]\nrate_hz: 20\nresolution: [75, 48]\n"
            "camera_model: pinhole\nintrinsics: [458.654, 457.296, 37.2, 24.1]\n"
            "distortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, 0.0002, 1.8e-05]\n").encode()
    rows = ["#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"]
    rows += [f"{t0 - 5_000_000 + k * 5_000_000},{0.01 * k},0.0,1.0,1,0,0,0" for k in range(4)]
    valid["state_groundtruth_estimate0/data.csv"] = ("\n".join(rows) + "\n").encode()
    (mav / "state_groundtruth_estimate0").mkdir()
    return mav, valid


@pytest.mark.parametrize("name", ["cam0/sensor.yaml", "cam1/data.csv", "state_groundtruth_estimate0/data.csv"])
@FUZZ
@given(data=st.data())
def test_euroc_sensor_yaml_and_csv_that_lie(euroc, name, data):
    from stereoslam.io.euroc import EurocSource

    mav, valid = euroc
    for n, raw in valid.items():
        (mav / n).write_bytes(data.draw(files(raw)) if n == name else raw)
    src = expect(EurocSource, mav, names=mav)
    if src is not None:
        assert isinstance(src.rig, StereoRig) and len(src) >= 1
        assert np.all(np.diff(src.timestamps_ns) > 0)


def test_euroc_scalars_float_times_and_missing_T_BS_are_one_line(euroc):
    from stereoslam.io.euroc import EurocSource

    mav, valid = euroc
    for n, raw in valid.items():
        (mav / n).write_bytes(raw)
    yaml0, csv1 = mav / "cam0" / "sensor.yaml", mav / "cam1" / "data.csv"
    cases = [(yaml0, b"just a scalar\n", rf"{yaml0}: expected a map of fields \(T_BS, .*\); got 'just a scalar'"),
             (yaml0, valid["cam0/sensor.yaml"].replace(b"T_BS", b"T_XX"), rf"{yaml0}: missing fields T_BS"),
             (yaml0, valid["cam0/sensor.yaml"].replace(b"resolution: [75, 48]", b"resolution: 75"),
              rf"{yaml0}: resolution must be a matrix; got the number 75.0"),
             (csv1, b"#t,f\n1403636579.763555584,a.png\n",
              rf"{csv1}:2: the timestamp \[ns\] must be an integer in \[0, \d+\]; got '1403636579.763555584'")]
    for path, raw, msg in cases:
        path.write_bytes(raw)
        with pytest.raises(DatasetError, match=f"^{msg}$"):
            EurocSource(mav)
        path.write_bytes(valid[str(path.relative_to(mav))])


@pytest.fixture(scope="module")
def middlebury(tmp_path_factory):
    folder = tmp_path_factory.mktemp("middlebury")
    write_image(folder / "im0.png", _img(1, (20, 30)))
    write_image(folder / "im1.png", _img(2, (20, 30)))
    calib = (b"cam0=[3979.911 0 1244.772; 0 3979.911 1019.507; 0 0 1]\n"
             b"cam1=[3979.911 0 1369.115; 0 3979.911 1019.507; 0 0 1]\n"
             b"doffs=124.343\nbaseline=193.001\nwidth=2964\nheight=1988\nndisp=270\nisint=0\n")
    return folder, calib


@FUZZ
@given(data=st.data())
def test_middlebury_calib_that_lies(middlebury, data):
    from stereoslam.io.middlebury import MiddleburySource

    folder, valid = middlebury
    (folder / "calib.txt").write_bytes(data.draw(files(valid)))
    src = expect(MiddleburySource, folder, names=folder / "calib.txt")
    if src is not None:
        _check_rig(src.rig)
        assert np.isfinite(src.doffs) and (src.ndisp is None or src.ndisp >= 1)


def test_middlebury_bad_cam0_names_file_line_and_field(middlebury):
    from stereoslam.io.middlebury import MiddleburySource

    folder, valid = middlebury
    calib = folder / "calib.txt"
    calib.write_bytes(valid.replace(b"cam0=[3979.911 0", b"cam0=[3979.911 e"))
    msg = rf"^{calib}:1: each value of cam0 must be a finite number in \[-1e\+12, 1e\+12\]; got 'e'$"
    with pytest.raises(DatasetError, match=msg):
        MiddleburySource(folder)
    calib.write_bytes(bytes(range(256)))
    with pytest.raises(DatasetError, match=rf"^{calib} is a binary file"):
        MiddleburySource(folder)


# ------------------------------------------------------------------- logs, maps and configs

def _observation_csv(d: Path):
    from stereoslam.sim.landmark_world import room_scenario
    from stereoslam.slam.fastslam.observations import write_observation_csv

    log = room_scenario(n_frames=3, seed=1)
    log.frames = [type(f)(f.z[:2], f.ids[:2]) for f in log.frames]  # a short file: mutations hit every part
    return write_observation_csv(d / "obs.csv", log)


_OBS = _bytes_of(_observation_csv)


@FUZZ
@given(raw=files(_OBS))
def test_observation_csv_that_lies(raw):
    from stereoslam.slam.fastslam.observations import read_observation_csv

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "obs.csv"
        p.write_bytes(raw)
        log = expect(read_observation_csv, p)
        if log is not None:
            z = np.concatenate([f.z for f in log.frames])
            assert np.all(np.isfinite(z)) and np.all(z[:, 2] > 0) and np.all(np.diff(log.t) > 0)


@pytest.mark.parametrize("d, msg", [("0.0", "the disparity d must be > 0 pixels"),
                                    ("-3", "the disparity d must be > 0"),
                                    ("1e9", r"observation \(u, v, d\) = .* is not of a 320x240 image")])
def test_observation_rows_with_impossible_disparity_name_file_and_line(tmp_path, d, msg):
    from stereoslam.slam.fastslam.observations import read_observation_csv

    p = tmp_path / "obs.csv"
    p.write_bytes(_OBS)
    lines = p.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("obs,"))
    cols = lines[k].split(",")
    cols[4] = d
    lines[k] = ",".join(cols)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=rf"^{re.escape(str(p))}:{k + 1}: {msg}"):
        read_observation_csv(p)


def _colour_table() -> bytes:
    from stereoslam.robocup.colour_table import ColourTable

    return ColourTable().to_toml().encode()


@FUZZ
@given(raw=files(_colour_table()))
def test_colour_table_that_lies(raw):
    from stereoslam.robocup.colour_table import ColourTable, load_colour_table

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "table.toml"
        p.write_bytes(raw)
        table = expect(load_colour_table, p, error=ConfigError)
        if table is not None:
            assert isinstance(table, ColourTable) and table.hue_lut().shape == (252,)


def _map_csv(d: Path):
    from stereoslam.io.landmark_map import write_map_csv
    from stereoslam.slam.fastslam.filter import LandmarkMap

    cov = np.stack([np.diag([0.01, 0.02, 0.03])] * 3)
    m = LandmarkMap(xyz=np.array([[1.0, 2, 3], [-1, 0.5, 2], [0, 0, 1]]), cov=cov, ids=np.array([0, 5, 9]),
                    count=np.array([3, 1, 7], np.int32))
    return write_map_csv(d / "map.csv", m)


@FUZZ
@given(raw=files(_bytes_of(_map_csv)))
def test_landmark_map_csv_that_lies(raw):
    from stereoslam.io.landmark_map import read_map_csv

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "map.csv"
        p.write_bytes(raw)
        out = expect(read_map_csv, p)
        if out is not None:
            ids, xyz, cov, count = out
            assert xyz.shape == (len(ids), 3) and cov.shape == (len(ids), 3, 3) and count.shape == ids.shape
            assert np.all(np.isfinite(xyz)) and np.all(np.isfinite(cov))


@FUZZ
@given(raw=st.sampled_from([b"t,v,omega\n0,0.1,0\n0.1,0.2,0.01\n0.2,0.2,0.02\n",
                            b"#timestamp [ns],v,omega\n1403636579763555584,0.1,0.25\n1403636579813555584,0.2,0.25\n"])
       .flatmap(files))
def test_odometry_file_that_lies(raw):
    from stereoslam.io.odometry import read_odometry

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "odo.csv"
        p.write_bytes(raw)
        odo = expect(read_odometry, p)
        if odo is not None:
            assert len(odo) >= 1 and np.all(np.diff(odo.t) > 0) and np.all(np.isfinite(odo.v))


_PIPELINE = (b'source = "sim:room?frames=5"\nprogram = "features"\nprograms = ["sad"]\nmax_frames = 20\n'
             b'control_file = "ctl"\n\n[disparity]\nmethod = "sad"\nmax_disparity = 48\nparams = { window = 5 }\n\n'
             b'[cloud]\nstep = 2\nmax_depth = 10.0\n\n[write_disparity]\npng = false\nevery = 3\n')


@FUZZ
@given(raw=files(_PIPELINE))
def test_pipeline_toml_that_lies(raw):
    from stereoslam.pipeline.config import PipelineConfig, load_config
    from stereoslam.pipeline.stage import make_stage

    def load_and_build(p):
        cfg = load_config(p)
        for name, options in cfg.stage_options.items():  # typed values reach the stages' own checks
            make_stage(name, options, where=str(p))
        return cfg

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "pipeline.toml"
        p.write_bytes(raw)
        cfg = expect(load_and_build, p, error=ConfigError)
        if cfg is not None:
            assert isinstance(cfg, PipelineConfig) and cfg.program in cfg.programs
            assert cfg.max_frames is None or (isinstance(cfg.max_frames, int) and cfg.max_frames >= 1)


@pytest.mark.parametrize("text, msg", [
    ("max_frames = true", "max_frames must be an integer >= 1; got True"),
    ('[cloud]\nstep = "two"', "cloud.step must be an integer; got 'two'"),
    ("[disparity]\nparams = 5", "disparity.params must be a table; got 5"),
    ("control_file = 3", "control_file must be a non-empty string; got 3"),
    ("cloud = 2", r"\[cloud\] must be a table of the cloud stage's parameters; got 2"),
    ("a = " + "[" * 3000 + "]" * 3000, "TOML nested too deeply to be a pipeline file"),
])
def test_pipeline_toml_values_of_the_wrong_type_name_key_value_and_type(tmp_path, text, msg):
    from stereoslam.pipeline.config import load_config

    p = tmp_path / "p.toml"
    p.write_text(text + "\n")
    with pytest.raises(ConfigError, match=f"^{re.escape(str(p))}: {msg}$"):
        load_config(p)
    p.write_bytes(b'source = "\xff"\n')
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(p))}:1: not UTF-8 text \(byte b'\\xff' at offset 10\)"):
        load_config(p)


@FUZZ
@given(raw=st.binary(max_size=600) | st.sampled_from([b"sad\n", b"features", b"\xff\xfesad", b"sad\x00"]))
def test_control_file_that_lies_never_stops_the_run(raw):
    from stereoslam.pipeline.programs import ProgramSwitcher

    with tempfile.TemporaryDirectory() as d:
        ctl = Path(d) / "control"
        ctl.write_bytes(raw)
        sw = ProgramSwitcher("features", ["features", "sad"], ctl)
        assert sw.at_frame(0) in ("features", "sad")
        assert (sw.current == "sad") == (raw.decode("utf-8", "replace").strip() == "sad")
        assert all(r.isprintable() for r in sw.rejected)  # logged names are one line
