"""The image chain of Kalomiros and Lygouras: stereo frames -> corners -> sparse disparity -> ``(u, v, d)``
observations for FastSLAM (with ML association; the features have no identities).

Per frame: corners of the left image (:func:`stereoslam.features.detect.detect_corners`, default
Shi-Tomasi, at most ``max_corners``), matched along the scanline by census Hamming distance with
uniqueness and left-right checks and subpixel disparity (:func:`stereoslam.stereo.sparse.match_sparse`,
the sparse stereo of "Stereo Calculation of Significant Points Using a FPGA") over the
half-open range ``[min_disparity, max_disparity)``; each accepted match becomes the observation
``(u, v, d)`` with its 64-bit census code as an 8-byte descriptor for descriptor gating. Matches
with ``d < min_disparity`` (too far) are dropped.

Odometry: a frame source from :mod:`stereoslam.sim.source`, and the KITTI and EuRoC folders that
``stereoslam sim room`` writes, carry wheel odometry in ``pair.gt.extra["odometry"]``; otherwise
it is passed in (``stereoslam fastslam --odometry FILE``).

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping and
   localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J. Reconfigurable
   Computing 2010).
.. [2] "Stereo Calculation of Significant Points Using a FPGA".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_choice, check_int
from stereoslam.errors import DatasetError, InputError
from stereoslam.slam.fastslam.observations import LandmarkObservations, ObservationLog


@dataclass(frozen=True)
class FrameObservationConfig:
    """Parameters of :func:`observations_from_frames`.

    Attributes
    ----------
    detector : {"shi-tomasi", "harris", "prewitt"}
    max_corners : int
        Corners per left image, strongest first.
    max_disparity : int
        Disparity search range ``[min_disparity, max_disparity)`` in pixels.
    min_disparity : int
    border : int
        Matches closer than this to the image border are dropped (census windows are clipped
        there).
    """

    detector: str = "shi-tomasi"
    max_corners: int = 80
    max_disparity: int = 48
    min_disparity: int = 1
    border: int = 6

    def __post_init__(self):
        check_choice("detector", self.detector, ("shi-tomasi", "harris", "prewitt"))
        object.__setattr__(self, "max_corners", check_int("max_corners", self.max_corners, 1))
        object.__setattr__(self, "min_disparity", check_int("min_disparity", self.min_disparity, 0))
        # half-open [min_disparity, max_disparity): at least one searched value
        object.__setattr__(self, "max_disparity",
                           check_int("max_disparity (exclusive, > min_disparity)", self.max_disparity,
                                     self.min_disparity + 1))
        object.__setattr__(self, "border", check_int("border", self.border, 0))


def frame_observations(pair, config: FrameObservationConfig | None = None) -> LandmarkObservations:
    """Observations ``(u, v, d)`` (ids -1, census descriptors) of one rectified stereo pair.

    Parameters
    ----------
    pair : StereoPair
        Rectified pair: ``left`` and ``right`` ``(H, W)`` uint8 grey or ``(H, W, 3)`` uint8 RGB
        (converted to grey), of the same shape.
    config : FrameObservationConfig, optional
        Detector, corner count, half-open disparity range ``[min_disparity, max_disparity)``
        (pixels; ``max_disparity`` is capped at ``W - 1``) and border; default
        ``FrameObservationConfig()``.

    Returns
    -------
    LandmarkObservations
        ``z`` ``(K, 3)`` float64 ``(u, v, d)`` in pixels of the accepted matches with
        ``d >= min_disparity`` (and > 0) and both the left pixel and its right match ``u - d``
        at least ``border`` pixels inside the image; ``ids`` all -1; ``descriptors``
        ``(K, 8)`` uint8, the bytes of each point's 64-bit census code (native byte order).

    Raises
    ------
    InputError
        If the images are not uint8, differ in shape, or the disparity range does not fit the
        image width (from :func:`stereoslam.stereo.sparse.match_sparse`).
    """
    from stereoslam.stereo.sparse import match_sparse

    cfg = config or FrameObservationConfig()
    left, right = pair.left, pair.right
    if left.ndim == 3:
        import cv2

        left = cv2.cvtColor(np.ascontiguousarray(left), cv2.COLOR_RGB2GRAY)
        right = cv2.cvtColor(np.ascontiguousarray(right), cv2.COLOR_RGB2GRAY)
    m = match_sparse(left, right, detector=cfg.detector, min_disparity=cfg.min_disparity,
                     max_disparity=min(cfg.max_disparity, left.shape[1] - 1), max_corners=cfg.max_corners)
    h, w = left.shape
    uv = m.uv.astype(np.float64)
    d = m.disparity.astype(np.float64)
    b = cfg.border
    keep = (uv[:, 0] >= b) & (uv[:, 0] <= w - 1 - b) & (uv[:, 1] >= b) & (uv[:, 1] <= h - 1 - b)
    keep &= np.isfinite(d) & (d >= max(cfg.min_disparity, 1e-6)) & (uv[:, 0] - d >= b)
    z = np.column_stack([uv[keep], d[keep]])
    desc = np.ascontiguousarray(m.descriptor[keep].astype(np.uint64)).view(np.uint8).reshape(-1, 8)
    return LandmarkObservations(z, None, desc)


def observations_from_frames(source, config: FrameObservationConfig | None = None, *, odometry=None,
                             T_base_cam=None, max_frames: int | None = None,
                             on_frame=None) -> ObservationLog:
    """Run the feature chain over a frame source and bundle the observations with odometry.

    Parameters
    ----------
    source : iterable of StereoPair
        E.g. ``open_source("sim:room?rounds=2")``; pairs need a rectified ``rig``.
    config : FrameObservationConfig, optional
    odometry : (v (T,), omega (T,)) or callable, optional
        Required unless the pairs carry ``gt.extra["odometry"]`` (simulated sources and their
        exports); a callable is called once with the frame times ``(T,)`` (seconds) and returns
        the two arrays (e.g. :func:`stereoslam.io.odometry.odometry_for_frames` on a file).
    T_base_cam : (4, 4), optional
        Camera mount; default the source's ``T_base_cam`` attribute, else the simulator's.
    max_frames : int, optional
        Stop after this many frames.
    on_frame : callable, optional
        ``on_frame(i, observations)`` after each frame.

    Returns
    -------
    ObservationLog
        With ``T_world_base_true`` when the pairs carry ground-truth base poses
        (``gt.extra["T_world_base"]``, the simulator), or else ground-truth camera poses
        ``gt.T_world_cam`` (datasets), which give the base poses in the frame of the first base
        pose: ``inv(B_0) @ B_i`` with ``B_i = T_world_cam_i @ inv(T_base_cam)``, so that the
        filter's planar world is the robot's start.

    Raises
    ------
    DatasetError
        A pair without a rectified rig, or without odometry when none is passed (the message
        names the frame, the source and ``--odometry``).
    """
    cfg = config or FrameObservationConfig()
    if T_base_cam is None:
        T_base_cam = getattr(source, "T_base_cam", None)
    if T_base_cam is None:
        from stereoslam.geometry.mount import T_base_cam as default_mount

        T_base_cam = default_mount()
    t, v, om, frames, gt_T, gt_cam = [], [], [], [], [], []
    rig = None
    name = getattr(source, "name", None) or "the source"
    for i, pair in enumerate(source):
        if max_frames is not None and i >= max_frames:
            break
        if pair.rig is None or not pair.rig.rectified:
            raise DatasetError(f"frame {i} has no rectified rig; FastSLAM needs (u, v, d) from a rectified pair")
        rig = rig or pair.rig
        extra = pair.gt.extra if pair.gt is not None else {}
        if odometry is None:
            if "odometry" not in extra:
                raise DatasetError(
                    f"frame {i} of {name} carries no wheel odometry; FastSLAM needs motion input: "
                    "give --odometry FILE (CSV t,v,omega)"
                )
            vi, wi = extra["odometry"]
            v.append(float(vi))
            om.append(float(wi))
        obs = frame_observations(pair, cfg)
        frames.append(obs)
        t.append(float(pair.timestamp))
        gt_T.append(extra.get("T_world_base"))
        gt_cam.append(None if pair.gt is None else pair.gt.T_world_cam)
        if on_frame is not None:
            on_frame(i, obs)
    if not frames:
        raise DatasetError("the source yielded no frames")
    n = len(frames)
    if odometry is not None:
        if callable(odometry):
            odometry = odometry(np.asarray(t))
        v, om = (np.asarray(a, dtype=np.float64)[:n] for a in odometry)
        if v.shape != (n,) or om.shape != (n,):
            raise InputError(f"odometry must hold {n} samples of v and omega")
    T_true = None
    if all(g is not None for g in gt_T):
        T_true = np.stack(gt_T)
    elif all(g is not None for g in gt_cam):
        B = np.stack(gt_cam) @ np.linalg.inv(T_base_cam)
        T_true = np.linalg.inv(B[0]) @ B
    return ObservationLog(np.asarray(t), np.asarray(v), np.asarray(om), frames, rig, T_base_cam,
                          T_world_base_true=T_true, meta={"chain": cfg.__dict__.copy()})
