"""Robot self-localisation from detected landmarks at known map positions.

As in section IV of "Real-Time 3D Environment Perception: An Application for Small Humanoid
Robots".

Frames: the map frame has x, y on the floor (metres) and heading theta about the vertical; the
robot frame has x forward and y to the left, with the camera at its origin looking along x, so a
point (X, Y, Z) in the camera frame (x right, y down, z forward) is at robot (Z, -X). The pose
``(x, y, theta)`` is the robot's position and heading in the map: ``m = R(theta) p + (x, y)``.

With two or more landmarks whose camera-frame centres are known (range from the stripe length,
bearing from the centre column, :func:`stereoslam.landmarks.detect.detect_landmarks`), the pose
is the least-squares rigid 2-D transform from their robot-frame to their map positions
(closed-form 2-D Procrustes/Kabsch, no scale).

References
----------
.. [1] D. Scharstein and A. J. Briggs, "Real-time recognition of self-similar landmarks", Image and
   Vision Computing 19 (2001) 763-772.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError, InputError
from stereoslam.landmarks.detect import LandmarkDetection


@dataclass(frozen=True)
class Pose2D:
    """Robot pose in the map: x, y (m), theta (rad); ``used_ids`` the landmarks it rests on;
    ``rms_m`` the rms residual of the fit (0 for exactly two landmarks up to range errors)."""

    x: float
    y: float
    theta: float
    used_ids: tuple
    rms_m: float

    def to_dict(self) -> dict:
        return {"x": self.x, "y": self.y, "theta_rad": self.theta, "theta_deg": float(np.degrees(self.theta)),
                "used_ids": list(self.used_ids), "rms_m": self.rms_m}


def load_landmark_map(path: str | Path) -> dict[int, tuple[float, float]]:
    """Read a landmark map YAML::

        landmarks:
          - {id: 3, x: 4.0, y: -0.5}
          - {id: 12, x: 4.0, y: 0.5}

    Returns ``{id: (x, y)}`` in metres.

    Parameters
    ----------
    path : str or Path
        The YAML file.

    Returns
    -------
    dict of int to (float, float)
        Map position ``(x, y)`` of each landmark's pattern centre, metres, in file order.

    Raises
    ------
    DatasetError
        The file is missing, not YAML, or an entry lacks ``id``/``x``/``y``, is not numeric,
        repeats an id or has a non-finite position.
    """
    from stereoslam.io._text import load_yaml, one_line, read_text

    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"landmark map file not found: {path}")
    data = load_yaml(read_text(path, "landmark map"), path)
    if not isinstance(data, dict) or not isinstance(data.get("landmarks"), list):
        raise DatasetError(f"{path}: expected a mapping with a 'landmarks' list")
    out: dict[int, tuple[float, float]] = {}
    for i, e in enumerate(data["landmarks"]):
        if not isinstance(e, dict) or not {"id", "x", "y"} <= set(e):
            raise DatasetError(f"{path}: landmark entry {i} needs id, x and y; got {one_line(repr(e), 100)}")
        try:
            lid, x, y = int(e["id"]), float(e["x"]), float(e["y"])
        except (TypeError, ValueError, OverflowError) as exc:
            raise DatasetError(f"{path}: landmark entry {i} has non-numeric values: {one_line(repr(e), 100)}") from exc
        if lid in out:
            raise DatasetError(f"{path}: landmark id {lid} is listed twice")
        if not (np.isfinite(x) and np.isfinite(y)):
            raise DatasetError(f"{path}: landmark {lid} position must be finite")
        out[lid] = (x, y)
    return out


def write_landmark_map(path: str | Path, landmark_map: dict) -> Path:
    """Write ``{id: (x, y)}`` in the layout :func:`load_landmark_map` reads.

    Parameters
    ----------
    path : str or Path
        Output YAML file (overwritten; the parent folder must exist).
    landmark_map : dict of int to (float, float)
        Map positions in metres.

    Returns
    -------
    Path
        ``path``; entries sorted by id.
    """
    import yaml

    path = Path(path)
    entries = [{"id": int(k), "x": float(v[0]), "y": float(v[1])} for k, v in sorted(landmark_map.items())]
    path.write_text(yaml.safe_dump({"landmarks": entries}, sort_keys=False))
    return path


def robot_points(detections) -> tuple[np.ndarray, list[int]]:
    """Robot-frame (forward, left) positions (N, 2) of detections with a camera-frame centre.

    The camera is taken to look along the robot's forward axis: forward = camera ``z``,
    left = -camera ``x`` (camera height and tilt are ignored).

    Parameters
    ----------
    detections : iterable of LandmarkDetection
        Detections; those whose ``centre_cam`` is not finite (no range) are skipped.

    Returns
    -------
    points : (N, 2) float64
        ``(forward, left)`` in metres.
    ids : list of int
        Landmark id of each row.
    """
    pts, ids = [], []
    for d in detections:
        c = np.asarray(d.centre_cam, np.float64)
        if np.all(np.isfinite(c)):
            pts.append([c[2], -c[0]])
            ids.append(int(d.landmark_id))
    return np.asarray(pts, np.float64).reshape(-1, 2), ids


def fit_pose_2d(robot_xy, map_xy) -> tuple[float, float, float, float]:
    """Least-squares rigid 2-D transform ``map = R(theta) robot + t``; returns (x, y, theta, rms).

    Parameters
    ----------
    robot_xy, map_xy : (N, 2) array_like, N >= 2
        Corresponding landmark positions in the robot frame (forward, left) and in the map,
        metres.

    Returns
    -------
    x, y : float
        Robot position in the map, metres (``t``).
    theta : float
        Robot heading in the map, radians in ``[-pi, pi]``.
    rms : float
        Root mean square residual of the fit, metres.

    Raises
    ------
    InputError
        Shapes differ or are not ``(N, 2)``, ``N < 2``, non-finite values, or all robot-frame
        points coincide.
    """
    p = np.asarray(robot_xy, np.float64)
    m = np.asarray(map_xy, np.float64)
    if p.shape != m.shape or p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"robot_xy and map_xy must both be (N, 2); got {p.shape} and {m.shape}")
    if p.shape[0] < 2:
        raise InputError(f"self-localisation needs at least 2 landmarks; got {p.shape[0]}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(m))):
        raise InputError("landmark positions must be finite")
    pc, mc = p.mean(axis=0), m.mean(axis=0)
    a, b = p - pc, m - mc
    if np.allclose(a, 0.0):
        raise InputError("the landmarks coincide in the robot frame; their positions cannot fix a heading")
    sxx = float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    sxy = float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    theta = float(np.arctan2(sxy, sxx))
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    t = mc - R @ pc
    res = (p @ R.T + t) - m
    return float(t[0]), float(t[1]), theta, float(np.sqrt(np.mean(np.sum(res ** 2, axis=1))))


def localise(detections: list[LandmarkDetection], landmark_map: dict) -> Pose2D:
    """Robot map pose from >= 2 detected landmarks listed in ``landmark_map``.

    Parameters
    ----------
    detections : list of LandmarkDetection
        Detections with ``centre_cam`` (call the detector with ``focal_px``).
    landmark_map : dict
        ``{id: (x, y)}`` map positions of the pattern centres (m).

    Returns
    -------
    Pose2D
        Map pose ``(x, y, theta)`` (metres, radians), the ids used and the fit residual (m).

    Raises
    ------
    InputError
        Fewer than 2 detections with a range have an id in ``landmark_map``.
    """
    pts, ids = robot_points(detections)
    sel = [i for i, lid in enumerate(ids) if lid in landmark_map]
    if len(sel) < 2:
        known = sorted({lid for lid in ids if lid in landmark_map})
        raise InputError(f"self-localisation needs >= 2 detected landmarks with a known map position and a range; "
                         f"got {len(sel)} (ids {known}; detected {sorted(ids)})")
    m = np.array([landmark_map[ids[i]] for i in sel], np.float64)
    x, y, th, rms = fit_pose_2d(pts[sel], m)
    return Pose2D(x, y, th, tuple(ids[i] for i in sel), rms)


def stereo_range_check(left: list[LandmarkDetection], right: list[LandmarkDetection], focal_px: float,
                       baseline_m: float, *, doffs_px: float = 0.0) -> list[dict]:
    """Compare each landmark's range from its stripe length with its stereo depth f B / (d + doffs).

    Landmarks are matched by ID between the rectified left and right detections; d is the
    difference of their centre columns (``x_right = x_left - d``).

    Parameters
    ----------
    left, right : list of LandmarkDetection
        Detections in the rectified left and right images.
    focal_px : float
        Focal length, pixels, > 0.
    baseline_m : float
        Stereo baseline, metres, > 0.
    doffs_px : float
        The rig's disparity offset (:attr:`~stereoslam.camera.model.StereoRig.doffs`, pixels); 0 for
        equal principal points.

    Returns
    -------
    list of dict
        ``{"id", "disparity_px", "depth_stereo_m", "depth_stripe_m", "rel_diff"}`` per matched landmark.
        ``depth_stereo_m`` is NaN for ``d + doffs_px <= 0``; ``rel_diff = (stripe - stereo) / stereo``, NaN
        when either depth is not finite.

    Raises
    ------
    InputError
        ``focal_px`` or ``baseline_m`` is not positive.
    """
    if not (focal_px > 0 and baseline_m > 0):
        raise InputError(f"focal_px and baseline_m must be > 0; got {focal_px}, {baseline_m}")
    by_id = {d.landmark_id: d for d in right}
    out = []
    for d in left:
        r = by_id.get(d.landmark_id)
        if r is None:
            continue
        disp = float(d.centre_uv[0] - r.centre_uv[0])
        z = focal_px * baseline_m / (disp + doffs_px) if disp + doffs_px > 0 else float("nan")
        out.append({"id": d.landmark_id, "disparity_px": disp, "depth_stereo_m": z, "depth_stripe_m": d.depth_m,
                    "rel_diff": (d.depth_m - z) / z if np.isfinite(z) and np.isfinite(d.depth_m) else float("nan")})
    return out
