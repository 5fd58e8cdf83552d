"""Semi-dense direct visual odometry and SLAM after LSD-SLAM: tracking, depth filter, keyframes, pose graph.

Public entry points: :func:`run_vo` (whole sequences, outputs on disk), :class:`DirectStereoSLAM`
(frame by frame), :class:`VOConfig` (LSD-SLAM defaults) and :func:`trajectory_error` (ATE/RPE).
Submodules are imported lazily, so importing this package is cheap.
"""

from __future__ import annotations

__all__ = ["run_vo", "DirectStereoSLAM", "VOResult", "VOConfig", "TrackerConfig", "DepthConfig",
           "trajectory_error"]

_WHERE = {
    "run_vo": "system", "DirectStereoSLAM": "system", "VOResult": "system",
    "VOConfig": "config", "TrackerConfig": "config", "DepthConfig": "config",
    "trajectory_error": "stereoslam.geometry.trajectory",
}


def __getattr__(name):
    if name in _WHERE:
        import importlib

        where = _WHERE[name]
        module = where if "." in where else f"{__name__}.{where}"
        return getattr(importlib.import_module(module), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
