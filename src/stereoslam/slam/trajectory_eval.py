"""Trajectory evaluation against ground truth, as evo and the KITTI odometry devkit compute it.

Behind ``stereoslam eval-trajectory EST GT``. The figures are evo's (``evo_ape``/``evo_rpe``
with ``-a`` or ``-as``) on the same files, and KITTI's ``t_rel``/``r_rel``:

1. **Read** TUM (``t tx ty tz qx qy qz qw``), KITTI (12 numbers a line, the 3x4 row-major
   ``T_world_cam``; times from a ``times.txt`` beside the file or in the dataset layout, else frame
   ``i`` at ``i / 10`` s, KITTI's 10 Hz, as :class:`stereoslam.io.kitti.KittiSource` does) and EuRoC
   ground truth (``state_groundtruth_estimate0/data.csv``, nanoseconds), which is the body's pose:
   the camera's is ``T_world_cam0 = T_world_body @ T_BS`` with ``T_BS`` from ``mav0/cam0/sensor.yaml``.
2. **Associate** by timestamp as ``evo.core.sync.associate_trajectories`` does: each pose of the
   shorter trajectory takes the nearest time of the longer one within ``max_diff`` seconds
   (evo's default 0.01 s).
3. **Align** the estimate onto the ground truth: ``se3`` (Umeyama, rigid, evo's ``-a``), ``sim3``
   (with scale, ``-as``; monocular) or ``none``. :func:`stereoslam.geometry.trajectory.umeyama`.
4. **ATE**: ``|p_est - p_gt|`` per pose (m): RMSE, mean, median, std, min, max (evo ``ape``,
   ``translation_part``).
5. **RPE** (evo ``rpe``, consecutive pairs): ``E = (G_i^-1 G_j)^-1 (P_i^-1 P_j)`` over pairs
   ``delta`` frames apart and over pairs 1 m of path apart (the path of the estimate, as evo,
   unless ``pairs_from_reference``), translation ``|t(E)|`` (m) and rotation angle of ``E`` (deg).
6. **KITTI** ``t_rel`` (%) and ``r_rel`` (deg/100 m): from every 10th frame, segments of 100, 200,
   ..., 800 m of ground-truth path, ``E = (P_i^-1 P_j)^-1 (G_i^-1 G_j)``, ``|t(E)| / len`` and the
   angle ``acos((tr R(E) - 1) / 2) / len``, averaged over all segments (the devkit's
   ``evaluate_odometry``, computed here in float64 where the devkit uses float32). A path shorter
   than 100 m has no segment: the figures are None and :attr:`KittiMetrics.note` says so.

References
----------
.. [1] S. Umeyama, "Least-squares estimation of transformation parameters between two point
   patterns", IEEE Trans. PAMI 13(4) (1991).
.. [2] J. Sturm, N. Engelhard, F. Endres, W. Burgard, D. Cremers, "A benchmark for the evaluation
   of RGB-D SLAM systems", IROS 2012 (ATE and RPE).
.. [3] A. Geiger, P. Lenz, R. Urtasun, "Are we ready for autonomous driving? The KITTI vision
   benchmark suite", CVPR 2012 (the odometry devkit's t_rel, r_rel).
.. [4] M. Grupp, evo: Python package for the evaluation of odometry and SLAM,
   https://github.com/MichaelGrupp/evo (the figures this module reproduces).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stereoslam._validate import check_choice
from stereoslam.errors import ConfigError, DatasetError, InputError

__all__ = ["FORMATS", "ALIGNMENTS", "KITTI_LENGTHS_M", "Trajectory", "ErrorStats", "RelativeError",
           "KittiMetrics", "TrajectoryEvaluation", "read_trajectory", "associate", "align_trajectory",
           "evaluate_trajectory", "evaluate_files"]

#: File formats :func:`read_trajectory` reads ("auto": from the first pose line).
FORMATS = ("auto", "tum", "kitti", "euroc")
#: Alignments of the estimate onto the ground truth (evo: ``-a``, ``-as``, nothing).
ALIGNMENTS = ("se3", "sim3", "none")
#: KITTI devkit segment lengths (m) and the step between first frames.
KITTI_LENGTHS_M = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
KITTI_STEP_FRAMES = 10
#: Frame rate given to a KITTI pose file without times.txt (KittiSource's).
KITTI_RATE_HZ = 10.0
#: Tolerance on ``|det R - 1|`` and ``|R^T R - I|`` for a pose read from a matrix file (KITTI's
#: files print 6-7 significant digits, which leaves ~1e-6).
ROTATION_TOL = 1e-4


@dataclass
class Trajectory:
    """Poses read from a file.

    Attributes
    ----------
    t : (N,) float64
        Timestamps, seconds.
    T_world_cam : (N, 4, 4) float64
        Poses (camera into world, metres).
    fmt : str
        ``"tum"``, ``"kitti"`` or ``"euroc"``.
    path : str
        The file.
    times_from : str
        Where ``t`` came from: the file itself, a ``times.txt`` path, or ``"frame index / 10 Hz"``.
    """

    t: np.ndarray
    T_world_cam: np.ndarray
    fmt: str
    path: str
    times_from: str = "file"

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class ErrorStats:
    """Statistics of one error array (evo's ``get_all_statistics`` less ``sse``); unit as named."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    n: int

    @classmethod
    def of(cls, e: np.ndarray) -> ErrorStats:
        e = np.asarray(e, np.float64)
        return cls(float(np.sqrt(np.mean(e**2))), float(np.mean(e)), float(np.median(e)), float(np.std(e)),
                   float(np.min(e)), float(np.max(e)), int(e.size))


@dataclass
class RelativeError:
    """RPE over pairs ``delta`` (frames or metres) apart: translation (m) and rotation (deg).

    ``trans_m``/``rot_deg`` are None, with a ``note``, when no pair exists (a path shorter than
    ``delta`` metres)."""

    delta: float
    unit: str
    trans_m: ErrorStats | None
    rot_deg: ErrorStats | None
    note: str = ""


@dataclass
class KittiMetrics:
    """KITTI odometry ``t_rel`` (%) and ``r_rel`` (deg/100 m), None when no segment fits."""

    t_rel_percent: float | None
    r_rel_deg_per_100m: float | None
    n_segments: int
    lengths_m: tuple = KITTI_LENGTHS_M
    step_frames: int = KITTI_STEP_FRAMES
    note: str = ""


@dataclass
class TrajectoryEvaluation:
    """Everything ``eval-trajectory`` reports (see the module docstring).

    Attributes
    ----------
    align : str
        ``se3``, ``sim3`` or ``none``.
    n_matched : int
        Associated pose pairs.
    path_length_m : float
        Ground-truth path over the associated poses.
    R, t, scale : (3, 3), (3,), float
        The alignment ``p_gt ~ scale R p_est + t`` applied (identity, zero, 1 for ``none``).
    sim3_scale : float or None
        The scale a Sim(3) alignment finds (whatever ``align`` is; None under 3 poses or when
        the positions are degenerate).
    ate_m : ErrorStats
        Absolute translation error after alignment, metres.
    ate_percent : float
        ATE RMSE as a percentage of ``path_length_m`` (NaN for a zero path).
    rpe_frames, rpe_metres : RelativeError
    kitti : KittiMetrics
    """

    align: str
    max_diff_s: float
    n_estimate: int
    n_ground_truth: int
    n_matched: int
    path_length_m: float
    R: np.ndarray
    t: np.ndarray
    scale: float
    sim3_scale: float | None
    ate_m: ErrorStats
    ate_percent: float
    rpe_frames: RelativeError
    rpe_metres: RelativeError
    kitti: KittiMetrics
    files: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """A JSON-ready dict (arrays as lists; NaN becomes null in :mod:`stereoslam.io.jsonfile`)."""
        from dataclasses import asdict

        d = asdict(self)
        d["R"] = self.R.tolist()
        d["t"] = self.t.tolist()
        d["kitti"]["lengths_m"] = list(self.kitti.lengths_m)
        return d


# --------------------------------------------------------------------------------------- reading

def _first_fields(path: Path) -> tuple[int, str, list[str]] | None:
    """``(line number, line, fields)`` of the first data line (not blank, not ``#``), or None."""
    from stereoslam.io._text import read_text

    for k, line in enumerate(read_text(path, "trajectory file").splitlines(), 1):
        s = line.strip()
        if s and not s.startswith("#"):
            return k, s, [x.strip() for x in s.split(",")] if "," in s else s.split()
    return None


def _detect(path: Path) -> str:
    first = _first_fields(path)
    if first is None:
        raise DatasetError(f"{path}: no poses (the file is empty or holds only comments)")
    k, line, parts = first
    if "," in line and len(parts) >= 8 and parts[0].isdigit():
        return "euroc"
    if len(parts) == 8:
        return "tum"
    if len(parts) == 12:
        return "kitti"
    raise DatasetError(f"{path}:{k}: expected 8 numbers (TUM 't tx ty tz qx qy qz qw'), 12 (KITTI 3x4 "
                       f"row-major pose) or an EuRoC CSV row; got {len(parts)}")


def _kitti_times(path: Path) -> Path | None:
    """``times.txt`` beside a KITTI pose file, or ``sequences/NN/times.txt`` for ``poses/NN.txt``."""
    for cand in (path.parent / "times.txt", path.parent.parent / "sequences" / path.stem / "times.txt"):
        if cand.is_file():
            return cand
    return None


def _data_lines(path: Path) -> list[int]:
    """Line numbers (1-based) of the pose lines of a KITTI file (not blank, not ``#``)."""
    from stereoslam.io._text import read_text

    return [k for k, ln in enumerate(read_text(path, "KITTI poses").splitlines(), 1)
            if ln.strip() and not ln.lstrip().startswith("#")]


def _check_rotations(T: np.ndarray, path: Path, lines=None) -> None:
    R = T[:, :3, :3]
    det = np.linalg.det(R)
    orth = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero((np.abs(det - 1) > ROTATION_TOL) | (orth > ROTATION_TOL))
    if bad.size:
        i = int(bad[0])
        where = f"{path}:{lines[i]}" if lines is not None else f"{path}: pose {i}"
        raise DatasetError(f"{where}: the 3x3 part is not a rotation (expected R^T R = I and det R = 1 within "
                           f"{ROTATION_TOL:g}); got det {det[i]:.6g}, max |R^T R - I| {orth[i]:.3g} "
                           f"({bad.size} such poses)")


def read_trajectory(path, fmt: str = "auto") -> Trajectory:
    """Read a trajectory file: TUM, KITTI or EuRoC ground truth (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : {"auto", "tum", "kitti", "euroc"}
        The format; ``auto`` decides from the first pose line (comma-separated with an integer
        nanosecond time and >= 8 columns: EuRoC; 8 numbers: TUM; 12: KITTI).

    Returns
    -------
    Trajectory
        ``T_world_cam``; for EuRoC the camera's pose ``T_world_body @ T_BS(cam0)``.

    Raises
    ------
    DatasetError
        Missing, empty or unreadable file; a line with the wrong column count (file, line and
        count named); a KITTI pose whose 3x3 part is not a rotation; EuRoC ground truth without
        ``mav0/cam0/sensor.yaml``; a ``times.txt`` whose count differs from the poses'.
    ConfigError
        ``fmt`` is not one of :data:`FORMATS`.
    """
    from stereoslam.io.euroc import _euroc_camera, read_euroc_groundtruth
    from stereoslam.io.kitti import read_kitti_poses, read_kitti_times
    from stereoslam.io.tum import read_tum

    check_choice("format", fmt, FORMATS)
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"trajectory file not found: {p}" if not p.is_dir() else
                           f"{p} is a folder; expected a trajectory file (TUM, KITTI or EuRoC CSV)")
    fmt = _detect(p) if fmt == "auto" else fmt
    times_from = "file"
    if fmt == "tum":
        t, T = read_tum(p)
    elif fmt == "kitti":
        T = read_kitti_poses(p)
        _check_rotations(T, p, _data_lines(p))
        tfile = _kitti_times(p)
        if tfile is not None:
            t = read_kitti_times(tfile)
            if len(t) != len(T):
                raise DatasetError(f"{tfile}: {len(t)} times for the {len(T)} poses of {p}")
            times_from = str(tfile)
        else:
            t = np.arange(len(T)) / KITTI_RATE_HZ
            times_from = f"frame index / {KITTI_RATE_HZ:g} Hz (no times.txt beside {p.name})"
    else:
        t_ns, T_world_body = read_euroc_groundtruth(p)
        sensor = p.parent.parent / "cam0" / "sensor.yaml"
        if not sensor.is_file():
            raise DatasetError(f"{p}: EuRoC ground truth is the body's pose; the body-to-camera transform T_BS "
                               f"comes from mav0/cam0/sensor.yaml, not found at {sensor}")
        _, T_B_c0 = _euroc_camera(sensor)
        t, T = t_ns * 1e-9, T_world_body @ T_B_c0
    if not len(t):
        raise DatasetError(f"{p}: no poses (the file is empty or holds only comments)")
    return Trajectory(np.asarray(t, np.float64), np.asarray(T, np.float64), fmt, str(p), times_from)


# ------------------------------------------------------------------------------ association, alignment

def _matching_indices(stamps_1: np.ndarray, stamps_2: np.ndarray, max_diff: float) -> tuple[np.ndarray, np.ndarray]:
    """evo's ``matching_time_indices``: for each of ``stamps_1`` the nearest of ``stamps_2``."""
    if len(stamps_2) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    if not np.all(np.diff(stamps_2) >= 0):  # evo's linear search
        j = np.array([int(np.argmin(np.abs(stamps_2 - s))) for s in stamps_1], dtype=int)
        ok = np.abs(stamps_2[j] - stamps_1) <= max_diff
        return np.flatnonzero(ok), j[ok]
    inside = (stamps_1 >= stamps_2[0] - max_diff) & (stamps_1 <= stamps_2[-1] + max_diff)
    j = np.minimum(np.searchsorted(stamps_2, stamps_1, side="right"), len(stamps_2) - 1)
    diff_ub = stamps_2[j] - stamps_1
    diff_lb = np.where(j > 0, stamps_1 - stamps_2[np.maximum(j - 1, 0)], np.inf)
    take_ub = (diff_ub <= max_diff) & (diff_ub < diff_lb)
    take_lb = ~take_ub & (diff_lb <= max_diff) & (diff_lb <= diff_ub)
    ok = inside & (take_ub | take_lb)
    best = np.where(take_ub, j, j - 1)
    return np.flatnonzero(ok), best[ok]


def associate(t_gt, t_est, max_diff: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Pair poses by time as ``evo.core.sync.associate_trajectories(gt, est, max_diff=...)``.

    Each time of the shorter trajectory (the estimate when both have as many) takes the nearest
    time of the other within ``max_diff``; two may take the same one.

    Parameters
    ----------
    t_gt, t_est : (N,), (M,) array_like
        Timestamps, seconds.
    max_diff : float
        Largest time difference of a pair, seconds (>= 0).

    Returns
    -------
    i_gt, i_est : (K,) int
        Indices of the pairs, in the order of the shorter trajectory.

    Raises
    ------
    InputError
        ``max_diff`` negative or not finite.
    """
    t_gt = np.asarray(t_gt, np.float64).ravel()
    t_est = np.asarray(t_est, np.float64).ravel()
    if not np.isfinite(max_diff) or max_diff < 0:
        raise InputError(f"max_diff must be a finite number >= 0 (seconds); got {max_diff}")
    if len(t_est) > len(t_gt):
        i_gt, i_est = _matching_indices(t_gt, t_est, max_diff)
    else:
        i_est, i_gt = _matching_indices(t_est, t_gt, max_diff)
    return i_gt, i_est


def _umeyama_checked(p_est: np.ndarray, p_gt: np.ndarray, with_scale: bool):
    """:func:`umeyama` with evo's degeneracy test (covariance rank < 2: no unique rotation)."""
    from stereoslam.geometry.trajectory import umeyama

    if len(p_est) < 3:
        raise InputError(f"an Umeyama alignment needs at least 3 associated poses; got {len(p_est)} "
                         "(use align 'none')")
    C = (p_gt - p_gt.mean(0)).T @ (p_est - p_est.mean(0)) / len(p_est)
    d = np.linalg.svd(C, compute_uv=False)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < 2:
        raise InputError(f"the {len(p_est)} associated positions are degenerate (all at one point or on one "
                         "line): the Umeyama alignment is not unique (use align 'none')")
    return umeyama(p_est, p_gt, with_scale=with_scale)


def align_trajectory(T_est, T_gt, align: str = "se3"):
    """Align ``T_est (N, 4, 4)`` onto ``T_gt`` as evo's ``traj_est.align(traj_ref, correct_scale)``.

    Parameters
    ----------
    T_est, T_gt : (N, 4, 4) array_like
        Associated poses (same N).
    align : {"se3", "sim3", "none"}
        Rigid Umeyama, Umeyama with scale, or nothing.

    Returns
    -------
    T_aligned : (N, 4, 4) float64
        ``[R R_i | s R t_i + t]``: rotations turned, translations scaled then moved.
    R : (3, 3), t : (3,), s : float
        The alignment (``p_gt ~ s R p_est + t``).

    Raises
    ------
    InputError
        Shapes differ; fewer than 3 poses or degenerate positions for ``se3``/``sim3``.
    ConfigError
        ``align`` unknown.
    """
    check_choice("align", align, ALIGNMENTS)
    E = np.asarray(T_est, np.float64)
    G = np.asarray(T_gt, np.float64)
    if E.shape != G.shape or E.ndim != 3 or E.shape[1:] != (4, 4):
        raise InputError(f"T_est and T_gt must both be (N, 4, 4); got {E.shape} and {G.shape}")
    if align == "none":
        return E.copy(), np.eye(3), np.zeros(3), 1.0
    R, t, s = _umeyama_checked(E[:, :3, 3], G[:, :3, 3], align == "sim3")
    out = E.copy()
    out[:, :3, :3] = R @ E[:, :3, :3]
    out[:, :3, 3] = (s * E[:, :3, 3]) @ R.T + t
    return out, R, t, s


# ----------------------------------------------------------------------------------------- metrics

def _inv(T: np.ndarray) -> np.ndarray:
    """Inverses of ``(N, 4, 4)`` rigid transforms."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[:, :3, :3], 1, 2)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, T[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def _angle_deg(R: np.ndarray) -> np.ndarray:
    """Rotation angles (deg) of ``(N, 3, 3)`` rotations: ``|log R|``, as evo's ``so3_log_angle``."""
    from scipy.spatial.transform import Rotation

    return np.degrees(Rotation.from_matrix(R).magnitude())


def _pairs_by_path(P: np.ndarray, delta: float) -> np.ndarray:
    """evo's ``filter_pairs_by_path`` (consecutive pairs): ``(K, 2)`` indices ``delta`` m of path apart."""
    steps = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1)
    ids, run = [0], 0.0
    for i, s in enumerate(steps.tolist(), 1):
        run += s
        if run >= delta:
            ids.append(i)
            run = 0.0
    return np.column_stack([ids[:-1], ids[1:]]).astype(int).reshape(-1, 2)


def _rpe(G: np.ndarray, P: np.ndarray, pairs: np.ndarray, delta: float, unit: str) -> RelativeError:
    if not len(pairs):
        note = (f"no pair {delta:g} m of path apart (the path is shorter)" if unit == "m"
                else f"no pair {delta:g} frames apart (fewer poses)")
        return RelativeError(delta, unit, None, None, note)
    i, j = pairs[:, 0], pairs[:, 1]
    Q_rel = _inv(G[i]) @ G[j]
    P_rel = _inv(P[i]) @ P[j]
    E = _inv(Q_rel) @ P_rel
    return RelativeError(delta, unit, ErrorStats.of(np.linalg.norm(E[:, :3, 3], axis=1)),
                         ErrorStats.of(_angle_deg(E[:, :3, :3])))


def kitti_metrics(T_gt, T_est, lengths=KITTI_LENGTHS_M, step: int = KITTI_STEP_FRAMES) -> KittiMetrics:
    """KITTI odometry ``t_rel`` (%) and ``r_rel`` (deg/100 m), the devkit's ``calcSequenceErrors``.

    Parameters
    ----------
    T_gt, T_est : (N, 4, 4) array_like
        Associated ground-truth and estimated poses (metres), frame by frame.
    lengths : sequence of float
        Segment lengths of ground-truth path (m).
    step : int
        Frames between first frames of segments (the devkit: 10, one second at 10 Hz).

    Returns
    -------
    KittiMetrics
        Means over all segments of ``|t(E)| / len`` (x 100: %) and of the angle of ``E`` over
        ``len`` (deg x 100: deg/100 m); None for both, with a note, when the ground-truth path is
        shorter than the shortest segment.
    """
    G = np.asarray(T_gt, np.float64)
    P = np.asarray(T_est, np.float64)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(G[:, :3, 3], axis=0), axis=1))])
    first, last, seg = [], [], []
    for f in range(0, len(G), step):
        for L in lengths:
            k = int(np.searchsorted(dist, dist[f] + L, side="right"))  # first i with dist[i] > dist[f] + L
            if k < len(G):
                first.append(f)
                last.append(k)
                seg.append(L)
    if not seg:
        return KittiMetrics(None, None, 0, tuple(lengths), step,
                            f"the ground-truth path is {dist[-1]:.1f} m; KITTI's t_rel and r_rel need a segment of "
                            f"{min(lengths):g} m or more")
    f, k, L = np.asarray(first), np.asarray(last), np.asarray(seg)
    E = _inv(_inv(P[f]) @ P[k]) @ (_inv(G[f]) @ G[k])
    r = np.arccos(np.clip(0.5 * (np.trace(E[:, :3, :3], axis1=1, axis2=2) - 1.0), -1.0, 1.0))
    t = np.linalg.norm(E[:, :3, 3], axis=1)
    return KittiMetrics(float(100 * np.mean(t / L)), float(100 * np.degrees(np.mean(r / L))), len(L),
                        tuple(lengths), step)


def evaluate_trajectory(est: Trajectory, gt: Trajectory, *, align: str = "se3", max_diff: float = 0.01,
                        delta_frames: int = 1, delta_m: float = 1.0,
                        pairs_from_reference: bool = False) -> TrajectoryEvaluation:
    """ATE, RPE per frame and per metre, Sim(3) scale and KITTI t_rel/r_rel of ``est`` against ``gt``.

    Parameters
    ----------
    est, gt : Trajectory
        The estimate and the ground truth (:func:`read_trajectory`).
    align : {"se3", "sim3", "none"}
        Alignment of the estimate (evo ``-a``, ``-as``, none).
    max_diff : float
        Largest time difference of an associated pair, seconds (evo's ``--t_max_diff``).
    delta_frames : int
        RPE frame distance (>= 1; evo ``--delta N --delta_unit f``).
    delta_m : float
        RPE path distance (m, > 0; evo ``--delta D --delta_unit m``).
    pairs_from_reference : bool
        Choose the per-metre pairs on the ground-truth path instead of the estimate's (evo
        ``--pairs_from_reference``).

    Returns
    -------
    TrajectoryEvaluation

    Raises
    ------
    InputError
        No common timestamps (within ``max_diff``), fewer than 3 matched poses or degenerate
        positions for an alignment.
    ConfigError
        ``align``, ``delta_frames``, ``delta_m`` or ``max_diff`` impossible.
    """
    check_choice("align", align, ALIGNMENTS)
    if isinstance(delta_frames, bool) or int(delta_frames) != delta_frames or delta_frames < 1:
        raise ConfigError(f"delta_frames must be an integer >= 1; got {delta_frames!r}")
    if not np.isfinite(delta_m) or delta_m <= 0:
        raise ConfigError(f"delta_m must be a number > 0 (metres); got {delta_m!r}")
    if not np.isfinite(max_diff) or max_diff < 0:
        raise ConfigError(f"max_diff must be a number >= 0 (seconds); got {max_diff!r}")
    i_gt, i_est = associate(gt.t, est.t, max_diff)
    if len(i_gt) == 0:
        indexed = [tr.path for tr in (est, gt) if tr.times_from.startswith("frame index")]
        hint = (f"; {' and '.join(indexed)} has no times.txt and is timed at frame index / {KITTI_RATE_HZ:g} Hz"
                if indexed else "")
        raise InputError(
            f"no common timestamps: {est.path} ({len(est)} poses, {est.t.min():.6f} to {est.t.max():.6f} s) and "
            f"{gt.path} ({len(gt)} poses, {gt.t.min():.6f} to {gt.t.max():.6f} s) have no pair within "
            f"{max_diff:g} s (try --max-diff, or check that both use the same clock{hint})")
    G, E = gt.T_world_cam[i_gt], est.T_world_cam[i_est]
    P, R, t, s = align_trajectory(E, G, align)
    sim3_scale = s if align == "sim3" else None
    if sim3_scale is None:
        try:
            sim3_scale = float(_umeyama_checked(E[:, :3, 3], G[:, :3, 3], True)[2])
        except InputError:
            sim3_scale = None
    ate = ErrorStats.of(np.linalg.norm(P[:, :3, 3] - G[:, :3, 3], axis=1))
    length = float(np.sum(np.linalg.norm(np.diff(G[:, :3, 3], axis=0), axis=1)))
    ids = np.arange(0, len(P), int(delta_frames))
    rpe_f = _rpe(G, P, np.column_stack([ids[:-1], ids[1:]]), int(delta_frames), "frames")
    rpe_m = _rpe(G, P, _pairs_by_path(G if pairs_from_reference else P, float(delta_m)), float(delta_m), "m")
    return TrajectoryEvaluation(
        align=align, max_diff_s=float(max_diff), n_estimate=len(est), n_ground_truth=len(gt), n_matched=len(P),
        path_length_m=length, R=R, t=t, scale=float(s), sim3_scale=sim3_scale, ate_m=ate,
        ate_percent=100 * ate.rmse / length if length > 0 else float("nan"),
        rpe_frames=rpe_f, rpe_metres=rpe_m, kitti=kitti_metrics(G, P),
        files={"estimate": est.path, "estimate_format": est.fmt, "estimate_times": est.times_from,
               "ground_truth": gt.path, "ground_truth_format": gt.fmt, "ground_truth_times": gt.times_from})


def evaluate_files(est_path, gt_path, *, est_format: str = "auto", gt_format: str = "auto",
                   **kwargs) -> TrajectoryEvaluation:
    """Read both files (:func:`read_trajectory`) and evaluate (:func:`evaluate_trajectory`).

    Parameters
    ----------
    est_path, gt_path : str or Path
        Estimate and ground-truth files.
    est_format, gt_format : {"auto", "tum", "kitti", "euroc"}
        Their formats.
    **kwargs
        ``align``, ``max_diff``, ``delta_frames``, ``delta_m``, ``pairs_from_reference`` of
        :func:`evaluate_trajectory`.

    Returns
    -------
    TrajectoryEvaluation

    Raises
    ------
    DatasetError, InputError, ConfigError
        As :func:`read_trajectory` and :func:`evaluate_trajectory`.
    """
    return evaluate_trajectory(read_trajectory(est_path, est_format), read_trajectory(gt_path, gt_format), **kwargs)
