"""Corner detectors (Prewitt-AND, Harris-Stephens, Shi-Tomasi), non-maximum suppression, census
descriptors, and the left-right feature consistency check.

One entry point, :func:`detect_corners` (``detector`` a key of :data:`DETECTORS`), with a frozen
config per detector (:func:`make_config`). Points are :class:`Features` (``uv`` (N, 2) float32
pixel ``(u, v)``, ``score`` (N,)), strongest first.

Modules
-------
detect
    :data:`DETECTORS`, :func:`make_config`, :func:`detect_corners`.
prewitt, harris, shi_tomasi
    The detectors and their response maps.
nms
    3x3 non-maximum suppression, minimum-distance selection, subpixel refinement.
census
    Census transform and Hamming distance.
consistency
    Left-right feature consistency check against a disparity map.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010): Prewitt-AND corners, thinning, left-right feature check.
.. [2] C. Harris and M. Stephens, "A combined corner and edge detector", Alvey Vision
   Conference 1988; as built in "ChipVision2 - A Stereo Vision System for Robots Based on
   Reconfigurable Hardware".
.. [3] J. Shi and C. Tomasi, "Good features to track", CVPR 1994; as selected in "Stereo
   Calculation of Significant Points Using a FPGA".
.. [4] R. Zabih and J. Woodfill, "Non-parametric local transforms for computing visual
   correspondence", ECCV 1994.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "detect": ["DETECTORS", "detect_corners", "make_config"],
    "consistency": ["ConsistencyResult", "check_feature_consistency"],
    "harris": ["HarrisConfig", "detect_harris", "harris_response"],
    "prewitt": ["PrewittConfig", "PrewittCornerMaps", "detect_prewitt", "prewitt_corner_maps", "thin_corner_map"],
    "shi_tomasi": ["ShiTomasiConfig", "detect_shi_tomasi", "min_eigenvalue_map"],
    "types": ["Features"],
    "census": ["census_transform", "hamming_distance", "census_bits"],
    "nms": ["nonmax_suppression_3x3", "select_min_distance", "refine_subpixel"],
}, submodules=["detect", "consistency", "harris", "prewitt", "shi_tomasi", "types", "census", "nms"])
