"""Whole FastSLAM runs from a source spec to an output folder (what ``stereoslam fastslam`` does).

Sources
-------
* ``landmarks:room?...`` - the landmark world (:func:`stereoslam.sim.landmark_world.open_landmark_log`),
  observations with known ids;
* ``*.csv`` - an observation + odometry CSV (:mod:`stereoslam.slam.fastslam.observations`);
* anything :func:`stereoslam.io.sources.open_source` opens (``sim:room?...``, dataset folders,
  bags with a rig file): the image chain (:mod:`stereoslam.slam.fastslam.frames`), with ML
  association; the wheel odometry comes from the pairs (the simulator and the KITTI/EuRoC
  folders it exports) or from an odometry file (``odometry=``, CSV ``t,v,omega``, read by
  :func:`stereoslam.io.odometry.read_odometry`).
"""

from __future__ import annotations

from pathlib import Path

from stereoslam._validate import check_output_dir
from stereoslam.errors import DatasetError, InputError
from stereoslam.slam.fastslam.filter import FastSLAMConfig, FastSLAMResult, run_fastslam
from stereoslam.slam.fastslam.observations import ObservationLog


def _is_log(spec) -> bool:
    """Whether ``spec`` names an observation log (landmark world or CSV) rather than images."""
    return isinstance(spec, str) and (spec.startswith("landmarks:") or spec.lower().endswith(".csv"))


def load_observation_log(spec, *, max_frames: int | None = None, rig=None, odometry=None,
                         chain_config=None, on_frame=None) -> ObservationLog:
    """The :class:`ObservationLog` of a source spec (see the module docstring).

    Parameters
    ----------
    spec : str, Path or FrameSource
        ``landmarks:room?...``, an observation CSV, any :func:`~stereoslam.io.sources.open_source`
        spec, or a source already opened.
    max_frames : int, optional
        Keep the first ``max_frames`` frames only.
    rig : str or Path, optional
        A rig file for an image source (:func:`~stereoslam.pipeline.runs._sources.open_with_rig`;
        an unrectified rig is rectified first).
    odometry : str or Path, optional
        An odometry file (CSV ``t,v,omega``) for an image source, replacing the pairs' own.
    chain_config : FrameObservationConfig, optional
        The image chain's settings (image sources only).
    on_frame : callable, optional
        Called per frame by the image chain.

    Returns
    -------
    ObservationLog

    Raises
    ------
    InputError
        An empty spec, ``max_frames`` < 1, or ``rig``/``odometry`` for a source that takes none.
    """
    spec = str(spec) if isinstance(spec, Path) else spec
    if spec is None or spec == "":
        raise InputError(f"source must be a non-empty spec or a frame source; got {spec!r}")
    if max_frames is not None and max_frames < 1:
        raise InputError(f"max_frames must be >= 1; got {max_frames}")
    if _is_log(spec) and (rig is not None or odometry is not None):
        raise InputError(f"{spec}: an observation log carries its own rig and odometry; "
                         "--rig and --odometry are for image sources")
    if isinstance(spec, str) and spec.startswith("landmarks:"):
        from stereoslam.sim.landmark_world import open_landmark_log

        if max_frames is not None:
            spec = spec + ("&" if "?" in spec else "?") + f"frames={int(max_frames)}"
        return open_landmark_log(spec)
    if isinstance(spec, str) and spec.lower().endswith(".csv"):
        from stereoslam.slam.fastslam.observations import read_observation_csv

        log = read_observation_csv(spec)
        if max_frames is not None and max_frames < len(log):
            log = ObservationLog(log.t[:max_frames], log.v[:max_frames], log.omega[:max_frames],
                                 log.frames[:max_frames], log.rig, log.T_base_cam, meta=log.meta)
        return log
    from stereoslam.pipeline.runs._sources import open_with_rig
    from stereoslam.slam.fastslam.frames import observations_from_frames

    motion = None
    if odometry is not None:
        from functools import partial

        from stereoslam.io.odometry import odometry_for_frames, read_odometry

        motion = partial(odometry_for_frames, read_odometry(odometry))  # called with the frame times
    source = open_with_rig(spec, rig)
    return observations_from_frames(source, chain_config, odometry=motion, max_frames=max_frames,
                                    on_frame=on_frame)


def run_fastslam_to_dir(spec, config: FastSLAMConfig, out_dir, *, max_frames: int | None = None,
                        rig=None, odometry=None, chain_config=None, progress=None) -> tuple[FastSLAMResult, dict]:
    """Load ``spec``, run FastSLAM and write every output into ``out_dir``.

    The weighted-mean trajectory is written to ``out_dir/trajectory_mean.tum`` frame by frame
    (flushed) while the filter runs; the image chain's observations go to
    ``out_dir/observations.csv``. The folder is held with :class:`stereoslam.io.commit.RunFolder`
    (locked, one commit per frame); SIGINT or SIGTERM ends the image chain at the next frame,
    and the filter and every output then cover the frames observed.

    Parameters
    ----------
    spec : str or Path
        See :func:`load_observation_log`.
    config : FastSLAMConfig
    out_dir : str or Path
    max_frames : int, optional
        Keep the first ``max_frames`` frames only.
    rig, odometry : str or Path, optional
        A rig file and an odometry file (CSV ``t,v,omega``) for an image source; see
        :func:`load_observation_log`.
    chain_config : FrameObservationConfig, optional
        The image chain's settings (image sources only).
    progress : callable, optional
        ``progress(done, total)`` after each step: for an image source the image chain's frames
        and then the filter's (``total`` is twice the frame count), else the filter's frames.

    Returns
    -------
    result : FastSLAMResult or None
        ``None`` when a signal stopped the run before its first frame.
    files : dict of str to Path
        Every file written.

    Raises
    ------
    InputError
        ``association="known"`` on observations without landmark ids, or an ``out_dir`` that
        cannot be written (a file, under a file, no permission), checked before ``spec`` is opened.
    """
    from stereoslam.io.commit import RunFolder, StoppingSource, stop_requested
    from stereoslam.io.tum import TumWriter
    from stereoslam.pipeline.runs.fastslam_outputs import write_fastslam_outputs
    from stereoslam.slam.fastslam.observations import write_observation_csv

    spec = str(spec)
    out = check_output_dir(out_dir, "out_dir")
    source, chain_step, n = spec, None, None
    if not _is_log(spec):
        from stereoslam.pipeline.runs._sources import frame_total, open_with_rig

        source = StoppingSource(open_with_rig(spec, rig))  # SIGINT/SIGTERM end the image chain's pass
        rig = None
        n = frame_total(source, max_frames)
    # the image chain writes nothing until it is done: each frame's commit only counts it
    with RunFolder(out) as folder:
        if not _is_log(spec):
            def chain_step(i, obs):
                folder.commit(i + 1)
                if progress is not None:
                    progress(i + 1, None if n is None else 2 * n)
        try:
            log = load_observation_log(source, max_frames=max_frames, rig=rig, odometry=odometry,
                                       chain_config=chain_config, on_frame=chain_step)
        except DatasetError:
            if _is_log(spec) or not stop_requested() or source.yielded:
                raise
            return None, {}  # stopped before the first frame
        if config.association == "known" and any((f.ids < 0).any() for f in log.frames):
            raise InputError("this source has observations without landmark ids; use --association ml")
        obs_csv = write_observation_csv(out / "observations.csv", log)
        done0 = len(log) if chain_step is not None else 0  # the image chain's steps came first
        total = done0 + len(log)
        with TumWriter(out / "trajectory_mean.tum") as tw:
            # the filter runs over every observed frame (it is quick beside the image chain)
            def on_frame(i, t, T_world_cam):
                tw.write(t, T_world_cam)
                folder.commit(i + 1)
                if progress is not None:
                    progress(done0 + i + 1, total)

            # a signal during the image chain ended it: the filter still runs the frames observed;
            # one during the filter pass (a long observation log) stops it at a frame boundary
            result = run_fastslam(log, config, on_frame=on_frame, stop=None if stop_requested() else stop_requested)
        if len(result.t) < len(log):  # stopped by a signal: every file holds the frames done
            log = log.head(len(result.t))
            obs_csv = write_observation_csv(out / "observations.csv", log)
        boxes = None
        # a dataset's world starts at the robot, with no room to draw; logs keep the landmark room
        room = (5.5, 4.2) if _is_log(spec) else None
        if spec.startswith("landmarks:"):
            from stereoslam.sim.landmark_world import make_landmark_world

            w = make_landmark_world()
            boxes, room = w.boxes, tuple(w.room_size[:2])
        elif spec.startswith("sim:"):
            from stereoslam.sim.room import RoomConfig

            rc = RoomConfig()
            boxes = [(*b.lo, *b.hi) for b in rc.boxes]
            room = tuple(rc.size[:2])
        paths = write_fastslam_outputs(result, out, log, room_size=room, boxes=boxes)
        paths["observations"] = obs_csv
    return result, paths
