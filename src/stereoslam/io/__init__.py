"""File formats and frame sources.

Modules
-------
sources
    :func:`open_source`, the folder, glob and video sources.
middlebury, kitti, euroc
    The dataset readers: Middlebury scenes, KITTI odometry and stereo 2012/2015, EuRoC MAV.
odometry
    Wheel-odometry files ``t, v, omega`` and their per-frame values.
live, rosbag
    Cameras and ROS bags.
images, pfm, ply, tum, rig_yaml, rig_formats, colormap
    Images, PFM disparity (``inf`` = invalid), PLY point clouds, TUM trajectories, rig files
    (the package's, OpenCV stereo calibrations, ROS ``camera_info`` pairs), colour-mapped
    disparity PNGs.
disparity_file
    Disparity files by suffix: ``.pfm``, KITTI 16-bit ``.png``, ``.npy`` (NaN in memory).
features_io, landmark_map
    The per-frame feature stream and the FastSLAM map CSV.
jsonfile
    Strict JSON (``null`` for NaN) for every JSON file and ``--json`` output.

Everything is loaded on first use (optional dependencies only when a reader needs them).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "sources": ["FrameSource", "ListSource", "VideoSource", "open_source"],
    "middlebury": ["MiddleburySource", "MotorcycleSource"],
    "kitti": ["KittiSource", "KittiStereoSource"],
    "euroc": ["EurocSource"],
    "odometry": ["OdometrySamples", "read_odometry", "odometry_for_frames"],
    "live": ["CameraSource", "open_camera"],
    "rosbag": ["RosbagSource", "open_rosbag"],
    "images": ["read_image", "write_image"],
    "pfm": ["read_pfm", "write_pfm", "read_disparity", "write_disparity"],
    "disparity_file": ["read_disparity_file", "write_disparity_file", "disparity_format"],
    "ply": ["read_ply", "write_ply", "PlyWriter"],
    "tum": ["read_tum", "write_tum", "TumWriter"],
    "rig_yaml": ["read_rig", "write_rig", "read_camera_info", "write_camera_info"],
    "rig_formats": ["read_opencv_rig", "write_opencv_rig", "read_ros_rig", "write_ros_rig",
                    "rig_from_camera_info", "rectification_matrices"],
    "colormap": ["colorize_disparity", "write_disparity_png", "add_colorbar", "disparity_picture"],
    "features_io": ["FeatureFrame", "FeatureCsvWriter", "read_features_csv", "write_features_csv",
                    "read_features_npz", "write_features_npz"],
    "landmark_map": ["read_map_csv", "write_map_csv"],
    "jsonfile": ["to_jsonable", "dumps_json", "write_json"],
}, submodules=["sources", "middlebury", "kitti", "euroc", "odometry", "live", "rosbag", "images", "pfm",
               "disparity_file", "ply", "tum", "rig_yaml", "rig_formats",
               "colormap", "features_io", "landmark_map", "jsonfile"])
