"""Geometry: SE(3)/Sim(3) Lie algebra, triangulation (Z = fB/(d + doffs)), point clouds, trajectories.

Modules
-------
lie
    ``hat``/``vee``, SO(3)/SE(3)/Sim(3) exponential and logarithm maps, inverses, adjoints.
triangulation
    Rectified stereo ``(u, v, d)`` to left-camera points and back, with covariances.
pointcloud
    Dense disparity maps to coloured point clouds.
trajectory
    Umeyama alignment, ATE and RPE (:class:`TrajectoryMetrics`).
mount
    The robot's camera mount ``T_base_cam``.

Everything is loaded on first use.

References
----------
.. [1] S. Umeyama, "Least-squares estimation of transformation parameters between two point
   patterns", IEEE Trans. Pattern Analysis and Machine Intelligence 13(4) (1991) 376-380.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "lie": ["hat", "vee", "so3_exp", "so3_log", "se3_exp", "se3_log", "se3_inverse", "se3_adjoint",
            "sim3_exp", "sim3_log", "sim3_inverse", "sim3_adjoint", "sim3_scale"],
    "mount": ["T_base_cam"],
    "pointcloud": ["PointCloud", "disparity_to_points"],
    "trajectory": ["umeyama", "align_rigid", "ate_rmse", "TrajectoryMetrics", "trajectory_error"],
    "triangulation": ["triangulate", "triangulation_jacobian", "triangulate_with_covariance",
                      "project_to_stereo"],
}, submodules=["lie", "mount", "pointcloud", "trajectory", "triangulation"])
