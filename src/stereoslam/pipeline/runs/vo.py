"""Whole direct VO/SLAM runs into a folder (what ``stereoslam vo`` and ``stereoslam slam`` do).

Files written into ``out_dir`` (the ``vo`` program of ``stereoslam run`` writes the same names):

* ``config.json``: the exact :class:`~stereoslam.slam.direct.config.VOConfig`, first;
* ``trajectory.tum``: ``T_world_cam`` of every tracked frame, flushed per frame, so a killed run
  leaves a valid file; rewritten with the final poses at the end (SLAM: optimised by the pose
  graph; both: rescaled where the disparity offset became known after the first keyframes);
* ``groundtruth.tum``: where the source has ground-truth camera poses, those poses in the
  estimate's world frame (moved so that they agree with the estimate at the first frame both
  have) at the same timestamps, so that ``evo_ape tum groundtruth.tum trajectory.tum -a``
  gives the ATE the run reports;
* ``keyframes.tum``, ``cloud.ply`` (semi-dense points, world frame) and ``timing.json``.
"""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from stereoslam._validate import check_output_dir
from stereoslam.io.jsonfile import write_json
from stereoslam.io.ply import write_ply
from stereoslam.io.tum import TumWriter, write_tum
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.system import VOResult, run_vo

__all__ = ["groundtruth_in_estimate_frame", "run_vo_to_dir", "vo_result", "write_vo_outputs"]


def run_vo_to_dir(source, config: VOConfig | None, out_dir, *, rig=None, max_frames: int | None = None,
                  T_world_cam0=None, progress=None) -> VOResult | None:
    """Run :func:`stereoslam.slam.direct.system.run_vo` and write its outputs into ``out_dir``.

    The folder is held with :class:`stereoslam.io.commit.RunFolder` (locked, one commit per
    frame); SIGINT or SIGTERM ends the source at the next frame, and the end-of-run files are
    written for the frames done.

    Parameters
    ----------
    source : str, Path, FrameSource or iterable of StereoPair
        A spec or a source; specs and rig files are opened with
        :func:`~stereoslam.pipeline.runs._sources.open_with_rig` (unrectified rigs are rectified).
    config, max_frames, T_world_cam0, progress
        As for :func:`~stereoslam.slam.direct.system.run_vo`; a
        :class:`~stereoslam.slam.direct.mono.MonoConfig` runs the monocular system
        (:func:`~stereoslam.slam.direct.mono.run_mono_vo`) instead.
    out_dir : path
        Output folder, created if needed (see the module docstring for its files).
    rig : str, Path or StereoRig, optional
        A rig file replacing the source's calibration (``--rig``).

    Returns
    -------
    VOResult or None
        ``None`` when a signal stopped the run before its first frame.

    Raises
    ------
    InputError
        ``out_dir`` cannot be written (a file, under a file, no permission), checked before the
        source is opened, or another run holds it.
    """
    cfg = config or VOConfig()
    out = check_output_dir(out_dir, "out_dir")
    if isinstance(source, str | Path) or rig is not None:
        from stereoslam.pipeline.runs._sources import open_with_rig

        source = open_with_rig(source, rig)
    from stereoslam.errors import InputError
    from stereoslam.io.commit import RunFolder, StoppingSource, stop_requested

    with RunFolder(out) as folder:  # locked; one commit per frame; SIGINT/SIGTERM end the source
        write_json(out / "config.json", asdict(cfg))
        frames = StoppingSource(source)
        done = 0

        with TumWriter(out / "trajectory.tum") as writer:
            def on_frame(o):
                nonlocal done
                if o.tracked:
                    writer.write(o.timestamp, o.T_world_cam)
                done += 1
                folder.commit(done)
                if progress is not None:
                    progress(o)

            try:
                # the cloud streams into cloud.ply keyframe by keyframe: a long run never holds it
                runner = run_vo
                if getattr(cfg, "mono", False):  # a MonoConfig: monocular LSD-SLAM on the left images
                    from stereoslam.slam.direct.mono import run_mono_vo as runner
                res = runner(frames, cfg, max_frames=max_frames, T_world_cam0=T_world_cam0, progress=on_frame,
                             cloud_path=out / "cloud.ply")
            except InputError:
                if done or not stop_requested():
                    raise
                return None  # stopped before the first frame: config.json and an empty trajectory
        write_vo_outputs(out, res, cfg)
    return res


def vo_result(system) -> VOResult:
    """The :class:`VOResult` of a :class:`~stereoslam.slam.direct.system.DirectStereoSLAM` that
    ran frame by frame (the pipeline's ``vo`` stage), without ground truth.

    Parameters
    ----------
    system : DirectStereoSLAM

    Returns
    -------
    VOResult
    """
    return system.result()


def groundtruth_in_estimate_frame(T_est, T_gt) -> np.ndarray | None:
    """Ground-truth poses moved into the estimate's world frame.

    Parameters
    ----------
    T_est, T_gt : (N, 4, 4) float64
        ``T_world_cam`` of the same frames, NaN where a frame has none.

    Returns
    -------
    (N, 4, 4) float64 or None
        ``T_est[k] @ inv(T_gt[k]) @ T_gt`` for ``k`` the first frame valid in both (NaN rows stay
        NaN), i.e. the truth in the frame the estimate starts in; ``None`` when no frame is
        valid in both.
    """
    E, G = np.asarray(T_est, np.float64), np.asarray(T_gt, np.float64)
    both = np.flatnonzero(np.isfinite(E).all(axis=(1, 2)) & np.isfinite(G).all(axis=(1, 2)))
    if not len(both):
        return None
    k = both[0]
    return E[k] @ np.linalg.inv(G[k]) @ G


def write_vo_outputs(out: Path, res: VOResult, cfg: VOConfig) -> None:
    """The end-of-run files: the final trajectory, ground truth, keyframes, cloud and timings.

    Parameters
    ----------
    out : Path
        The output folder.
    res : VOResult
        With ``gt_T_world_cam``, ``groundtruth.tum`` is written (see the module docstring).
    cfg : VOConfig
        The configuration the run used.

    The final poses replace the streamed ``trajectory.tum``: the pose graph (``cfg.slam``) and the
    rescaling once the disparity offset is known
    (:meth:`~stereoslam.slam.direct.system.DirectStereoSLAM._rescale_past`) move poses after they
    were streamed.
    """
    if res.tracked.any():
        tmp = out / "trajectory.tum.tmp"
        write_tum(tmp, res.t[res.tracked], res.T_world_cam[res.tracked])
        os.replace(tmp, out / "trajectory.tum")
    if res.gt_T_world_cam is not None:
        gt = groundtruth_in_estimate_frame(res.T_world_cam, res.gt_T_world_cam)
        if gt is not None:
            has = np.isfinite(gt).all(axis=(1, 2))
            write_tum(out / "groundtruth.tum", res.t[has], gt[has])
    kf_t = np.arange(len(res.T_world_kf), dtype=np.float64)
    if len(res.T_world_kf):
        write_tum(out / "keyframes.tum", kf_t, res.T_world_kf)
    if res.cloud_path is None:  # run_vo_to_dir streamed it already
        write_ply(out / "cloud.ply", res.cloud_xyz, res.cloud_rgb)
    write_json(out / "timing.json", res.timing_table())
