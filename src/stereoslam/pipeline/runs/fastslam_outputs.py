"""Outputs of a FastSLAM run: TUM trajectories, the map as CSV and PLY, and Kalomiros and
Lygouras's Fig. 5 (the map and the path).

Files written by :func:`write_fastslam_outputs` into ``out_dir``:

* ``trajectory_mean.tum`` / ``trajectory_best.tum``: ``T_world_cam`` of the weighted-mean
  particle pose and of the final best particle's ancestral path (TUM, quaternion w-last);
* ``groundtruth.tum``: where the log has ground truth, the true ``T_world_cam`` in the same world
  frame and at the same timestamps, so that ``evo_ape tum groundtruth.tum trajectory_mean.tum -a``
  gives ``ate_mean`` of ``metrics.json``;
* ``map.csv``: the best particle's landmarks, header
  ``id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,count`` (metres, m^2);
* ``map.ply``: the same points (colour by height);
* ``map_and_path.png``: room outline, landmarks as dots, estimated and true paths (Fig. 5);
* ``config.json``: the exact :class:`~stereoslam.slam.fastslam.filter.FastSLAMConfig`;
* ``metrics.json``: ATE / map RMSE when the log has ground truth, and run statistics (strict
  JSON: ``null`` where a figure is undefined).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from stereoslam.io.jsonfile import write_json
from stereoslam.io.landmark_map import write_map_csv


def plot_map_and_path(result, room_size=(5.5, 4.2), path_true=None, out_png=None, *, title=None,
                      boxes=None, landmarks_true=None, min_height: float | None = 0.05):
    """Kalomiros and Lygouras's Fig. 5: the room outline, the map landmarks as dots and the robot paths (top view).

    Parameters
    ----------
    result : FastSLAMResult
    room_size : (float, float) or None
        Room floor ``(W, H)`` in metres (outline ``[0, W] x [0, H]``); ``None`` for a world
        without a known room (a dataset's, whose origin is the start pose): no outline, limits
        from the data.
    path_true : (T, 4, 4) or (T, 2+) array_like, optional
        True base poses or ``(x, y, ...)`` rows.
    out_png : str or Path, optional
        Where to save the PNG (matplotlib Agg); the figure is returned either way.
    boxes : (B, 6) array_like, optional
        Furniture ``(x0, y0, z0, x1, y1, z1)`` drawn as grey rectangles.
    landmarks_true : (M, 3) array_like, optional
        True landmarks, drawn as small crosses.
    min_height : float or None
        Landmarks lower than this (metres; floor texture corners) are drawn as faint small dots
        so that the room's walls and furniture stand out as in Kalomiros and Lygouras's figure; ``None`` draws
        all alike.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(7.0, 5.6), dpi=110)
    if room_size is not None:
        W, H = (float(s) for s in room_size[:2])
        ax.add_patch(Rectangle((0, 0), W, H, fill=False, lw=2.0, ec="black", label="room"))
    if boxes is not None:
        for b in np.asarray(boxes, dtype=float).reshape(-1, 6):
            ax.add_patch(Rectangle((b[0], b[1]), b[3] - b[0], b[4] - b[1], fc="0.85", ec="0.5"))
    if landmarks_true is not None:
        lt = np.asarray(landmarks_true, dtype=float)
        ax.plot(lt[:, 0], lt[:, 1], "x", color="0.6", ms=3, label="true landmarks")
    lm = result.landmarks.xyz
    low = lm[:, 2] < min_height if min_height is not None else np.zeros(len(lm), bool)
    if low.any():
        ax.plot(lm[low, 0], lm[low, 1], ".", color="0.75", ms=2,
                label=f"floor landmarks ({int(low.sum())}, z < {min_height:g} m)")
    ax.plot(lm[~low, 0], lm[~low, 1], ".", color="tab:blue", ms=5,
            label=f"map ({int((~low).sum())} landmarks)")
    if path_true is not None:
        pt = np.asarray(path_true, dtype=float)
        xy = pt[:, :2, 3] if pt.ndim == 3 else pt[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], "-", color="0.3", lw=1.2, label="true path")
    est = result.T_world_base_mean[:, :2, 3]
    ax.plot(est[:, 0], est[:, 1], "-", color="tab:red", lw=1.2, label="estimated path (mean)")
    ax.set_aspect("equal")
    if room_size is not None:
        ax.set_xlim(-0.3, W + 0.3)
        ax.set_ylim(-0.3, H + 0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    cfg = result.config
    ax.set_title(title or f"FastSLAM {cfg.version}.0, {cfg.n_particles} particles, "
                 f"{cfg.association} association")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    if out_png is not None:
        Path(out_png).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out_png)
    plt.close(fig)
    return fig


def write_fastslam_outputs(result, out_dir, log=None, *, room_size=(5.5, 4.2), boxes=None) -> dict:
    """Write every output of a run (see the module docstring).

    Parameters
    ----------
    result : FastSLAMResult
    out_dir : str or Path
    log : ObservationLog, optional
        The run's input; its ground truth (if any) gives ``metrics.json`` and the true path.
    room_size : (float, float) or None
        Room floor ``(W, H)`` in metres for the figure; ``None`` where the world has no known room.
    boxes : (B, 6) array_like, optional
        Furniture boxes drawn in the figure.

    Returns
    -------
    dict of str to Path
        Every file written.
    """
    from stereoslam.io.ply import write_ply
    from stereoslam.io.tum import write_tum

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "trajectory_mean": write_tum(out / "trajectory_mean.tum", result.t, result.T_world_cam_mean),
        "trajectory_best": write_tum(out / "trajectory_best.tum", result.t, result.T_world_cam_best),
        "map_csv": write_map_csv(out / "map.csv", result.landmarks),
    }
    xyz = result.landmarks.xyz
    if len(xyz):
        zn = (xyz[:, 2] - xyz[:, 2].min()) / max(float(np.ptp(xyz[:, 2])), 1e-9)
        rgb = np.column_stack([255 * zn, 80 + 0 * zn, 255 * (1 - zn)]).astype(np.uint8)
    else:
        rgb = None
    paths["map_ply"] = write_ply(out / "map.ply", xyz, rgb)
    metrics = {
        "frames": len(result.t), "landmarks": len(result.landmarks), "n_updates": result.n_updates,
        "n_resamples": result.n_resamples, "elapsed_s": result.elapsed_s,
        "updates_per_s": result.updates_per_s,
    }
    path_true = None
    lm_true = None
    if log is not None and log.T_world_base_true is not None:
        from stereoslam.slam.fastslam.evaluate import evaluate_fastslam

        if len(result.t) >= 3:  # the rigid alignment of the ATE needs three frames (a run stopped early has fewer)
            metrics.update(asdict(evaluate_fastslam(result, log)))
        path_true = log.T_world_base_true
        lm_true = log.landmarks_true
        paths["groundtruth"] = write_tum(out / "groundtruth.tum", result.t, path_true @ log.T_base_cam)
    paths["figure"] = out / "map_and_path.png"
    plot_map_and_path(result, room_size, path_true, paths["figure"], boxes=boxes, landmarks_true=lm_true)
    paths["config"] = write_json(out / "config.json", asdict(result.config))
    paths["metrics"] = write_json(out / "metrics.json", metrics)
    return paths
