"""Whole FastSLAM runs from a source spec to an output folder (what ``stereoslam fastslam`` does).

Sources
-------
* ``landmarks:room?...`` - the landmark world (:func:`stereoslam.sim.landmark_world.open_landmark_log`),
  observations with known ids;
* ``*.csv`` - an observation + odometry CSV (:mod:`stereoslam.slam.fastslam.observations`);
* anything :func:`stereoslam.io.sources.open_source` opens (``sim:room?...``, dataset folders):
  the image chain (:mod:`stereoslam.slam.fastslam.frames`); needs odometry in the pairs
  (simulated sources) and ML association.
"""

from __future__ import annotations

from pathlib import Path

from stereoslam.errors import InputError
from stereoslam.slam.fastslam.filter import FastSLAMConfig, FastSLAMResult, run_fastslam
from stereoslam.slam.fastslam.observations import ObservationLog


def load_observation_log(spec: str, *, frames: int | None = None, chain_config=None,
                         on_frame=None) -> ObservationLog:
    """The :class:`ObservationLog` of a source spec (see the module docstring).

    Parameters
    ----------
    spec : str
        ``landmarks:room?...``, an observation CSV, or any :func:`~stereoslam.io.sources.open_source` spec.
    frames : int, optional
        Keep the first ``frames`` frames only.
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
        An empty spec or ``frames`` < 1.
    """
    if not isinstance(spec, str) or not spec:
        raise InputError(f"source must be a non-empty string; got {spec!r}")
    if frames is not None and frames < 1:
        raise InputError(f"frames must be >= 1; got {frames}")
    if spec.startswith("landmarks:"):
        from stereoslam.sim.landmark_world import open_landmark_log

        if frames is not None:
            spec = spec + ("&" if "?" in spec else "?") + f"frames={int(frames)}"
        return open_landmark_log(spec)
    if spec.lower().endswith(".csv"):
        from stereoslam.slam.fastslam.observations import read_observation_csv

        log = read_observation_csv(spec)
        if frames is not None and frames < len(log):
            log = ObservationLog(log.t[:frames], log.v[:frames], log.omega[:frames], log.frames[:frames],
                                 log.rig, log.T_base_cam, meta=log.meta)
        return log
    from stereoslam.io.sources import open_source
    from stereoslam.slam.fastslam.frames import observations_from_frames

    source = open_source(spec)
    return observations_from_frames(source, chain_config, max_frames=frames, on_frame=on_frame)


def run_fastslam_to_dir(spec: str, config: FastSLAMConfig, out_dir, *, frames: int | None = None,
                        chain_config=None, progress=None) -> tuple[FastSLAMResult, dict]:
    """Load ``spec``, run FastSLAM and write every output into ``out_dir``.

    The weighted-mean trajectory is written to ``out_dir/trajectory_mean.tum`` frame by frame
    (flushed) while the filter runs; the image chain's observations go to
    ``out_dir/observations.csv``.

    Parameters
    ----------
    spec : str
        See :func:`load_observation_log`.
    config : FastSLAMConfig
    out_dir : str or Path
    frames : int, optional
        Keep the first ``frames`` frames only.
    chain_config : FrameObservationConfig, optional
        The image chain's settings (image sources only).
    progress : callable, optional
        ``progress(i, n)`` after each frame.

    Returns
    -------
    result : FastSLAMResult
    files : dict of str to Path
        Every file written.

    Raises
    ------
    InputError
        ``association="known"`` on observations without landmark ids.
    """
    from stereoslam.io.tum import TumWriter
    from stereoslam.pipeline.runs.fastslam_outputs import write_fastslam_outputs
    from stereoslam.slam.fastslam.observations import write_observation_csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = load_observation_log(spec, frames=frames, chain_config=chain_config)
    if config.association == "known" and any((f.ids < 0).any() for f in log.frames):
        raise InputError("this source has observations without landmark ids; use --association ml")
    obs_csv = write_observation_csv(out / "observations.csv", log)
    with TumWriter(out / "trajectory_mean.tum") as tw:
        def on_frame(i, t, T_world_cam):
            tw.write(t, T_world_cam)
            if progress is not None:
                progress(i, len(log))

        result = run_fastslam(log, config, on_frame=on_frame)
    boxes = None
    room = (5.5, 4.2)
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
