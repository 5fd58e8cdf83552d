"""File formats and frame sources.

Modules
-------
sources
    :func:`open_source` and the folder, Middlebury, KITTI, EuRoC and video sources.
live, rosbag
    Cameras and ROS bags.
images, pfm, ply, tum, rig_yaml, colormap
    Images, PFM disparity (``inf`` = invalid), PLY point clouds, TUM trajectories, rig YAML and
    ROS ``CameraInfo``, colour-mapped disparity PNGs.
features_io, landmark_map
    The per-frame feature stream and the FastSLAM map CSV.
jsonfile
    Strict JSON (``null`` for NaN) for every JSON file and ``--json`` output.

Everything is loaded on first use (optional dependencies only when a reader needs them).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "sources": ["FrameSource", "ListSource", "MiddleburySource", "MotorcycleSource", "KittiSource",
                "EurocSource", "VideoSource", "open_source"],
    "live": ["CameraSource", "open_camera"],
    "rosbag": ["RosbagSource", "open_rosbag"],
    "images": ["read_image", "write_image"],
    "pfm": ["read_pfm", "write_pfm", "read_disparity", "write_disparity"],
    "ply": ["read_ply", "write_ply", "PlyWriter"],
    "tum": ["read_tum", "write_tum", "TumWriter"],
    "rig_yaml": ["read_rig", "write_rig", "read_camera_info", "write_camera_info"],
    "colormap": ["colorize_disparity", "write_disparity_png"],
    "features_io": ["FeatureFrame", "FeatureCsvWriter", "read_features_csv", "write_features_csv",
                    "read_features_npz", "write_features_npz"],
    "landmark_map": ["read_map_csv", "write_map_csv"],
    "jsonfile": ["to_jsonable", "dumps_json", "write_json"],
}, submodules=["sources", "live", "rosbag", "images", "pfm", "ply", "tum", "rig_yaml", "colormap",
               "features_io", "landmark_map", "jsonfile"])
