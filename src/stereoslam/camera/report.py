"""Calibration report: where corners were seen (coverage) and per-view reprojection errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.camera.calibrate import CameraCalibration, StereoCalibration
from stereoslam.errors import InputError


def coverage_grid(points, size, grid=(8, 6)) -> np.ndarray:
    """Which cells of a ``grid = (cols, rows)`` partition of the image hold at least one corner.

    Parameters
    ----------
    points : sequence of (M, 2) arrays
        Corners of every view, pixels.
    size : (int, int)
        Image ``(width, height)``.
    grid : (int, int)

    Returns
    -------
    (rows, cols) int64
        Corner count per cell; ``(counts > 0).mean()`` is the covered fraction.
    """
    gx, gy = int(grid[0]), int(grid[1])
    if gx < 1 or gy < 1:
        raise InputError(f"grid must be positive (cols, rows); got {grid}")
    w, h = size
    counts = np.zeros((gy, gx), np.int64)
    for p in points:
        p = np.asarray(p, np.float64).reshape(-1, 2)
        ix = np.clip((p[:, 0] / w * gx).astype(int), 0, gx - 1)
        iy = np.clip((p[:, 1] / h * gy).astype(int), 0, gy - 1)
        np.add.at(counts, (iy, ix), 1)
    return counts


def _camera_panels(ax_cov, ax_err, cal: CameraCalibration, title: str, stereo_rms=None):
    import matplotlib.pyplot as plt

    w, h = cal.camera.size
    counts = coverage_grid(cal.image_points, (w, h))
    ax_cov.imshow(counts > 0, extent=(0, w, h, 0), cmap="Greens", vmin=0, vmax=2.5, alpha=0.5)
    cmap = plt.get_cmap("tab20")
    for i, p in enumerate(cal.image_points):
        ax_cov.plot(p[:, 0], p[:, 1], ".", ms=2, color=cmap(i % 20))
    ax_cov.set_xlim(0, w)
    ax_cov.set_ylim(h, 0)
    ax_cov.set_aspect("equal")
    ax_cov.set_title(f"{title}: corners of {len(cal.used)} views, {100 * (counts > 0).mean():.0f}% of cells")
    names = list(cal.used) + list(cal.dropped)
    ax_err.bar(range(len(cal.used)), [cal.per_view_rms[n] for n in cal.used], color="tab:blue")
    for i, n in enumerate(cal.dropped, start=len(cal.used)):
        ax_err.axvspan(i - 0.4, i + 0.4, color="tab:red", alpha=0.3)
        why = "not found" if "not found" in cal.dropped[n] else "outlier"
        ax_err.text(i, 0.02, why, rotation=90, fontsize=6, ha="center", va="bottom",
                    transform=ax_err.get_xaxis_transform())
    if stereo_rms:
        xs = [names.index(n) for n in stereo_rms if n in names]
        ax_err.plot(xs, [stereo_rms[names[x]] for x in xs], "k_", ms=10, label="stereo")
        ax_err.legend(loc="upper right", fontsize=7)
    ax_err.set_xticks(range(len(names)))
    ax_err.set_xticklabels(names, rotation=90, fontsize=6)
    ax_err.set_ylabel("RMS (px)")
    ax_err.set_title(f"{title}: reprojection RMS {cal.rms:.3f} px (red: dropped)")


def calibration_report(result, path) -> Path:
    """Write the report figure (PNG or PDF by suffix).

    Parameters
    ----------
    result : StereoCalibration or CameraCalibration
    path : str or Path

    Returns
    -------
    Path of the written file.
    """
    import matplotlib.pyplot as plt

    if isinstance(result, StereoCalibration):
        sides = [("left", result.left), ("right", result.right)]
    elif isinstance(result, CameraCalibration):
        sides = [("camera", result)]
    else:
        raise InputError(f"expected a StereoCalibration or CameraCalibration; got {type(result).__name__}")
    fig, axes = plt.subplots(2, len(sides), figsize=(6.5 * len(sides), 8), squeeze=False)
    for j, (name, cal) in enumerate(sides):
        stereo_rms = None
        if isinstance(result, StereoCalibration):
            stereo_rms = {n: v[j] for n, v in result.per_view_rms.items()}
        _camera_panels(axes[0, j], axes[1, j], cal, name, stereo_rms)
    if isinstance(result, StereoCalibration):
        fig.suptitle(f"stereo RMS {result.rms:.3f} px over {len(result.used)} pairs, "
                     f"baseline {result.rig.baseline * 100:.2f} cm")
    fig.tight_layout()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
