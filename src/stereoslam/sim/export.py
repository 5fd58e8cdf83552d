"""Write a simulated sequence as a KITTI-odometry or EuRoC-MAV dataset folder.

Both layouts are those :func:`stereoslam.io.sources.open_source` reads (see ALGORITHMS.md,
"Dataset layouts"), ground truth included. Files are written frame by frame and flushed, so an
interrupted export leaves a consistent, shorter dataset: ``OUT`` is held with
:class:`stereoslam.io.commit.RunFolder` (locked, ``OUT/frames.commit`` counts the finished
frames), SIGINT and SIGTERM stop the export at the next frame, and ``sim.json`` then gives the
frames written.

KITTI odometry (``format="kitti"``)::

    OUT/sequences/NN/image_0/000000.png      left, grey
    OUT/sequences/NN/image_1/000000.png      right, grey
    OUT/sequences/NN/calib.txt               P0..P3 (3x4, row-major; P1 = P3 with -f B), Tr
    OUT/sequences/NN/times.txt               seconds, one a line
    OUT/poses/NN.txt                         T_cam0(0)_cam0(i), 12 numbers row-major (KITTI
                                             convention: relative to the first left camera)
    OUT/odometry/NN.txt                      t v omega (wheel odometry, see sim.odometry)
    OUT/sequences/NN/disp_0/000000.pfm       left disparity (only with ``disparity=True``)
    OUT/sim.json                             spec, rig, T_world_cam0(0) (room frame of pose 0)

EuRoC MAV (``format="euroc"``)::

    OUT/mav0/cam0|cam1/data.csv              #timestamp [ns],filename
    OUT/mav0/cam0|cam1/data/<ns>.png
    OUT/mav0/cam0|cam1/sensor.yaml           T_BS (camera in the robot base = body frame),
                                             intrinsics [fu, fv, cu, cv], zero distortion
    OUT/mav0/state_groundtruth_estimate0/data.csv   body pose in the room frame, q w-first,
                                             velocity, zero biases
    OUT/mav0/odometry0/data.csv              #timestamp [ns],v [m s^-1],omega [rad s^-1]
    OUT/mav0/cam0/disparity/<ns>.pfm         (only with ``disparity=True``)
    OUT/sim.json

Timestamps in nanoseconds are ``round(t * 1e9)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import InputError
from stereoslam.io.commit import RunFolder, stop_requested
from stereoslam.io.jsonfile import write_json

FORMATS = ("kitti", "euroc")


def _fmt(values) -> str:
    return " ".join(f"{float(x):.12e}" for x in np.ravel(values))


def _check_out(marker: Path, overwrite: bool, data_dirs) -> None:
    """Refuse a non-empty ``marker`` folder unless ``overwrite``; then remove the frame files
    (``*.png``, ``*.pfm``) an earlier export left in ``data_dirs``, so no stale frame remains."""
    if marker.exists() and any(marker.iterdir()):
        if not overwrite:
            raise InputError(f"{marker} already holds data; choose another --out folder or pass overwrite")
        for d in data_dirs:
            if d.is_dir():
                for f in d.iterdir():
                    if f.is_file() and f.suffix in (".png", ".pfm"):
                        f.unlink()


def _write_meta(out: Path, source, fmt: str, T0: np.ndarray, n: int) -> None:
    rig = source.rig
    meta = {
        "generator": "stereoslam.sim",
        "format": fmt,
        "spec": source.describe() if hasattr(source, "describe") else str(source.name),
        "frames": n,
        "rig": {"f": rig.f, "cx": rig.cx, "cy": rig.cy, "baseline": rig.baseline, "size": list(rig.size)},
        "T_world_cam0_first": np.asarray(T0).tolist(),
        "T_base_cam": np.asarray(source.T_base_cam).tolist(),
        "room_size": list(source.scene.config.size),
    }
    write_json(out / "sim.json", meta)


def export_kitti(source, out, sequence: str = "00", *, disparity: bool = False, overwrite: bool = False,
                 progress=None) -> Path:
    """Write ``source`` (a :class:`stereoslam.sim.source.SimSource`) as a KITTI sequence.

    Parameters
    ----------
    source : SimSource
    out : str or Path
        Dataset root; ``sequences/NN`` and ``poses/NN.txt`` are created under it.
    sequence : str
        Two-digit sequence name.
    disparity : bool
        Also write the exact left disparity as PFM (``inf`` = invalid) in ``disp_0/``.
    overwrite : bool
        Allow writing into a sequence folder that already holds files.
    progress : callable, optional
        Called as ``progress(i, n)`` after each frame.

    Returns
    -------
    Path
        The sequence folder (``OUT/sequences/NN``), which ``open_source`` opens.
    """
    from stereoslam.io.images import write_image
    from stereoslam.io.pfm import write_disparity

    if not (isinstance(sequence, str) and sequence.isdigit() and len(sequence) == 2):
        raise InputError(f"KITTI sequence must be two digits like '00'; got {sequence!r}")
    out = Path(out)
    seq = out / "sequences" / sequence
    with RunFolder(out) as folder:  # locked; one commit per frame; SIGINT/SIGTERM stop it
        _check_out(seq, overwrite, [seq / "image_0", seq / "image_1", seq / "disp_0"])
        for sub in ("image_0", "image_1") + (("disp_0",) if disparity else ()):
            (seq / sub).mkdir(parents=True, exist_ok=True)
        (out / "poses").mkdir(parents=True, exist_ok=True)
        (out / "odometry").mkdir(parents=True, exist_ok=True)
        rig = source.rig
        f, cx, cy, B = rig.f, rig.cx, rig.cy, rig.baseline
        P0 = np.array([[f, 0, cx, 0], [0, f, cy, 0], [0, 0, 1, 0]], dtype=np.float64)
        P1 = P0.copy()
        P1[0, 3] = -f * B
        Tr = np.hstack([np.eye(3), np.zeros((3, 1))])
        (seq / "calib.txt").write_text(
            "".join(f"{k}: {_fmt(P)}\n" for k, P in (("P0", P0), ("P1", P1), ("P2", P0), ("P3", P1), ("Tr", Tr)))
        )
        n = len(source)
        T0_inv = np.linalg.inv(source.T_world_cam[0])
        _write_meta(out, source, "kitti", source.T_world_cam[0], n)
        odo = source.odometry
        done = 0
        with open(seq / "times.txt", "w") as ft, open(out / "poses" / f"{sequence}.txt", "w") as fp, \
                open(out / "odometry" / f"{sequence}.txt", "w") as fo:
            fo.write("# t [s] v [m/s] omega [rad/s]: wheel odometry over (t[i-1], t[i]]\n")
            for i in range(n):
                if stop_requested():
                    break
                pair = source[i]
                name = f"{i:06d}"
                write_image(seq / "image_0" / f"{name}.png", pair.left)
                write_image(seq / "image_1" / f"{name}.png", pair.right)
                if disparity:
                    write_disparity(seq / "disp_0" / f"{name}.pfm", pair.gt.disparity)
                ft.write(f"{pair.timestamp:.9e}\n")
                fp.write(_fmt((T0_inv @ pair.gt.T_world_cam)[:3, :]) + "\n")
                fo.write(f"{odo.t[i]:.6f} {odo.v[i]:.12e} {odo.omega[i]:.12e}\n")
                for fh in (ft, fp, fo):
                    fh.flush()
                folder.commit(done := i + 1)
                if progress is not None:
                    progress(i, n)
        if done != n:  # stopped by a signal: sim.json counts the frames on disk
            _write_meta(out, source, "kitti", source.T_world_cam[0], done)
        return seq


def _sensor_yaml(T_BS: np.ndarray, rig, rate: float, comment: str) -> str:
    data = ", ".join(f"{x:.15g}" for x in np.ravel(T_BS))
    w, h = rig.size
    return (
        "# General sensor definitions.\n"
        "sensor_type: camera\n"
        f"comment: {comment}\n\n"
        "# Sensor extrinsics wrt. the body-frame.\n"
        "T_BS:\n  cols: 4\n  rows: 4\n"
        f"  data: [{data}]\n\n"
        "# Camera specific definitions.\n"
        f"rate_hz: {rate:g}\n"
        f"resolution: [{w}, {h}]\n"
        "camera_model: pinhole\n"
        f"intrinsics: [{rig.f:.15g}, {rig.f:.15g}, {rig.cx:.15g}, {rig.cy:.15g}] #fu, fv, cu, cv\n"
        "distortion_model: radial-tangential\n"
        "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n"
    )


def export_euroc(source, out, *, disparity: bool = False, overwrite: bool = False, progress=None) -> Path:
    """Write ``source`` (a :class:`stereoslam.sim.source.SimSource`) as an EuRoC MAV folder.

    The EuRoC body frame is the robot base; ``T_BS`` of cam0 is the camera mount and cam1 sits
    ``baseline`` metres along cam0's ``x``.

    Parameters
    ----------
    source : SimSource
    out : str or Path
        Dataset root; ``mav0/`` and ``sim.json`` are created under it.
    disparity : bool
        Also write the exact left disparity as PFM (``inf`` = invalid) in ``cam0/disparity/``.
    overwrite : bool
        Allow writing into a ``mav0`` folder that already holds files.
    progress : callable, optional
        Called as ``progress(i, n)`` after each frame.

    Returns
    -------
    Path
        ``OUT`` (holding ``mav0/``), which ``open_source`` opens.
    """
    from scipy.spatial.transform import Rotation

    from stereoslam.io.images import write_image
    from stereoslam.io.pfm import write_disparity

    out = Path(out)
    mav = out / "mav0"
    with RunFolder(out) as folder:  # locked; one commit per frame; SIGINT/SIGTERM stop it
        _check_out(mav, overwrite, [mav / "cam0" / "data", mav / "cam1" / "data", mav / "cam0" / "disparity"])
        for sub in ("cam0/data", "cam1/data", "state_groundtruth_estimate0", "odometry0") + (
            ("cam0/disparity",) if disparity else ()
        ):
            (mav / sub).mkdir(parents=True, exist_ok=True)
        rig = source.rig
        T_bc0 = np.asarray(source.T_base_cam, dtype=np.float64)
        T_c0_c1 = np.linalg.inv(rig.T_right_left)
        rate = float(getattr(source.spec, "rate", 10.0)) if hasattr(source, "spec") else 10.0
        (mav / "cam0" / "sensor.yaml").write_text(_sensor_yaml(T_bc0, rig, rate, "stereoslam.sim left camera"))
        (mav / "cam1" / "sensor.yaml").write_text(
            _sensor_yaml(T_bc0 @ T_c0_c1, rig, rate, "stereoslam.sim right camera")
        )
        n = len(source)
        _write_meta(out, source, "euroc", source.T_world_cam[0], n)
        path, odo = source.path, source.odometry
        quat = Rotation.from_matrix(path.T_world_base[:, :3, :3]).as_quat()  # x, y, z, w
        done = 0
        with open(mav / "cam0" / "data.csv", "w") as f0, open(mav / "cam1" / "data.csv", "w") as f1, \
                open(mav / "state_groundtruth_estimate0" / "data.csv", "w") as fg, \
                open(mav / "odometry0" / "data.csv", "w") as fo:
            for fh in (f0, f1):
                fh.write("#timestamp [ns],filename\n")
            fg.write(
                "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
                "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
                "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
                "b_a_RS_S_z [m s^-2]\n"
            )
            fo.write("#timestamp [ns],v [m s^-1],omega [rad s^-1]\n")
            for i in range(n):
                if stop_requested():
                    break
                pair = source[i]
                ns = int(round(pair.timestamp * 1e9))
                write_image(mav / "cam0" / "data" / f"{ns}.png", pair.left)
                write_image(mav / "cam1" / "data" / f"{ns}.png", pair.right)
                if disparity:
                    write_disparity(mav / "cam0" / "disparity" / f"{ns}.pfm", pair.gt.disparity)
                f0.write(f"{ns},{ns}.png\n")
                f1.write(f"{ns},{ns}.png\n")
                p = path.T_world_base[i, :3, 3]
                qx, qy, qz, qw = quat[i]
                th = path.xy_theta[i, 2]
                vel = path.v[i] * np.array([np.cos(th), np.sin(th), 0.0])
                vals = [*p, qw, qx, qy, qz, *vel] + [0.0] * 6
                fg.write(f"{ns}," + ",".join(f"{x:.12e}" for x in vals) + "\n")
                fo.write(f"{ns},{odo.v[i]:.12e},{odo.omega[i]:.12e}\n")
                for fh in (f0, f1, fg, fo):
                    fh.flush()
                folder.commit(done := i + 1)
                if progress is not None:
                    progress(i, n)
        if done != n:  # stopped by a signal: sim.json counts the frames on disk
            _write_meta(out, source, "euroc", source.T_world_cam[0], done)
        return out


def export_dataset(source, out, format: str = "kitti", **kwargs) -> Path:
    """Write ``source`` in ``format`` (``"kitti"`` or ``"euroc"``); returns what ``open_source``
    opens. Keyword arguments go to :func:`export_kitti` / :func:`export_euroc`.

    Parameters
    ----------
    source : SimSource
        A simulated source with at least one frame (it must carry ``rig``, ``path``,
        ``odometry``, ``T_world_cam``, ``T_base_cam`` and ``scene``).
    out : str or Path
        Dataset root.
    format : str
        ``"kitti"`` or ``"euroc"``.
    **kwargs
        ``sequence`` (KITTI only), ``disparity``, ``overwrite``, ``progress``.

    Returns
    -------
    Path
        The KITTI sequence folder or the EuRoC root.

    Raises
    ------
    InputError
        Unknown ``format``, a source that is not simulated or has no frames, a bad KITTI
        sequence name, or an output folder that already holds data without ``overwrite``.
    """
    if format not in FORMATS:
        raise InputError(f"unknown dataset format {format!r}; expected one of {', '.join(FORMATS)}")
    for need in ("rig", "path", "odometry", "T_world_cam", "T_base_cam", "scene"):
        if not hasattr(source, need):
            raise InputError(f"export needs a simulated source (stereoslam.sim.source.SimSource); "
                             f"got {type(source).__name__} without .{need}")
    if len(source) < 1:
        raise InputError("nothing to export: the source has no frames")
    if format == "kitti":
        return export_kitti(source, out, **kwargs)
    return export_euroc(source, out, **kwargs)
