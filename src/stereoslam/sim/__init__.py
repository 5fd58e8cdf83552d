"""Synthetic worlds with exact ground truth.

Modules
-------
room, textures
    A textured box room ray-cast by a rectified stereo rig (depth, disparity, occlusion).
paths, odometry
    Robot paths (Kalomiros and Lygouras's almost-circular loop, figure eight, ...) and wheel odometry.
source
    ``sim:`` frame sources (:func:`open_sim`).
landmark_world
    3-D point landmarks with ids seen as ``(u, v, d)``: FastSLAM logs.
landmark_scene
    Scenes with Scharstein-Briggs landmark cards.
chessboard
    Chessboard views for calibration.
robocup_field
    A RoboCup field with ball and lines.
export
    KITTI / EuRoC folders of a simulated run.

Everything is loaded on first use.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "room": ["RoomScene", "RoomConfig", "RenderedFrame", "Box", "Poster", "default_rig"],
    "textures": ["make_texture", "TEXTURE_NAMES"],
    "paths": ["RobotPath", "make_path", "PATH_KINDS", "planar_to_T", "wrap_angle"],
    "odometry": ["Odometry", "wheel_odometry", "integrate_unicycle"],
    "source": ["SimSource", "SimSpec", "open_sim", "parse_sim_spec"],
    "landmark_world": ["LandmarkWorld", "LandmarkWorldConfig", "make_landmark_world", "visible_landmarks",
                       "observe", "simulate_landmark_log", "room_scenario", "open_landmark_log"],
    "landmark_scene": ["LandmarkScene", "render_world", "detection_scene", "textured_scene",
                       "localisation_scene"],
    "chessboard": ["synthetic_rig", "render_chessboard", "RenderConfig", "ViewsConfig", "ChessboardViews",
                   "synthetic_views"],
    "robocup_field": ["RoboCupScene", "FieldSpec", "FieldCamera", "render_field", "visible_lines"],
    "export": ["export_dataset", "export_kitti", "export_euroc"],
}, submodules=["room", "textures", "paths", "odometry", "source", "landmark_world", "landmark_scene",
               "chessboard", "robocup_field", "export"])
