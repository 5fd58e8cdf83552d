"""Whole direct VO/SLAM runs into a folder (what ``stereoslam vo`` and ``stereoslam slam`` do).

Files written into ``out_dir``:

* ``config.json``: the exact :class:`~stereoslam.slam.direct.config.VOConfig`, first;
* ``trajectory.tum``: ``T_world_cam`` of every tracked frame, flushed per frame, so a killed run
  leaves a valid file; in SLAM mode rewritten with the optimised poses at the end;
* ``keyframes.tum``, ``cloud.ply`` (semi-dense points, world frame) and ``timing.json``.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from stereoslam.io.ply import write_ply
from stereoslam.io.tum import TumWriter, write_tum
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.system import VOResult, run_vo

__all__ = ["run_vo_to_dir", "write_vo_outputs"]


def run_vo_to_dir(source, config: VOConfig | None, out_dir, *, max_frames: int | None = None,
                  T_world_cam0=None, progress=None) -> VOResult:
    """Run :func:`stereoslam.slam.direct.system.run_vo` and write its outputs into ``out_dir``.

    Parameters
    ----------
    source, config, max_frames, T_world_cam0, progress
        As for :func:`~stereoslam.slam.direct.system.run_vo`.
    out_dir : path
        Output folder, created if needed (see the module docstring for its files).

    Returns
    -------
    VOResult
    """
    cfg = config or VOConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(asdict(cfg), indent=2, default=list))

    with TumWriter(out / "trajectory.tum") as writer:
        def on_frame(o):
            if o.tracked:
                writer.write(o.timestamp, o.T_world_cam)
            if progress is not None:
                progress(o)

        res = run_vo(source, cfg, max_frames=max_frames, T_world_cam0=T_world_cam0, progress=on_frame)
    write_vo_outputs(out, res, cfg)
    return res


def write_vo_outputs(out: Path, res: VOResult, cfg: VOConfig) -> None:
    """The end-of-run files: optimised trajectory (SLAM), keyframes, cloud and timings.

    Parameters
    ----------
    out : Path
        The output folder.
    res : VOResult
    cfg : VOConfig
        The configuration the run used; with ``cfg.slam`` the optimised trajectory replaces
        ``trajectory.tum``.
    """
    if cfg.slam and res.tracked.any():
        tmp = out / "trajectory.tum.tmp"
        write_tum(tmp, res.t[res.tracked], res.T_world_cam[res.tracked])
        os.replace(tmp, out / "trajectory.tum")
    kf_t = np.arange(len(res.T_world_kf), dtype=np.float64)
    if len(res.T_world_kf):
        write_tum(out / "keyframes.tum", kf_t, res.T_world_kf)
    write_ply(out / "cloud.ply", res.cloud_xyz, res.cloud_rgb)
    (out / "timing.json").write_text(json.dumps(res.timing_table(), indent=2))
