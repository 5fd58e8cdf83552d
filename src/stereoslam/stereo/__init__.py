"""Dense and sparse stereo matching, left-right checks, subpixel refinement, hole filling, metrics.

Dense matching goes through one call, :func:`compute_disparity`, whose ``method`` is a row of
:data:`~stereoslam.stereo.methods.MATCHERS` (:data:`METHODS`: ``"sad"``, ``"census"``, ``"sgm"``,
``"mldp"``, ``"bt"``, ``"shirai"``, ``"opencv-bm"``, ``"opencv-sgbm"``), each with a frozen config
of paper defaults. Sparse matching of significant points is :func:`match_sparse`. Disparity is
left-referenced (``x_right = x_left - d``), float32, NaN where invalid.

Disparity ranges
----------------
A searched range is the half-open interval ``[min_disparity, max_disparity)``: ``max_disparity``
is **exclusive** everywhere in stereoslam (every function, config, CLI flag and manifest), as in
``range(min_disparity, max_disparity)`` and OpenCV's ``minDisparity`` + ``numDisparities``. The
number of searched disparities is ``num_disparities = max_disparity - min_disparity`` (a derived
value; a cost volume has that many planes, plane ``k`` holding ``d = min_disparity + k``).
``compute_disparity(L, R, "sad", 0, 64)`` and ``match_sparse(L, R, max_disparity=64)`` both
search ``d = 0 .. 63``. Other meanings get other names: ``min_valid_disparity`` /
``max_valid_disparity`` for validity thresholds, ``colour_range`` (or ``vmin`` / ``vmax``) for
colour-map limits; a kernel that takes the inclusive last value calls it ``d_last``.

Modules
-------
methods
    The matcher table (:class:`MatcherSpec`, :data:`MATCHERS`).
dense, configs
    :func:`compute_disparity`, :func:`make_config` and the per-method configs.
block, sgm, mldp, btdp, shirai, opencv
    The matchers; public cost volumes and per-method doors (:func:`sad_cost_volume`,
    :func:`census_cost_volume`, :func:`mldp_tags`, ...).
sparse
    Census matching of significant points.
postprocess, metrics, synthetic
    Post-processing steps, Middlebury-style metrics and KITTI D1, synthetic pairs with ground truth.
dataset_eval
    One matcher over every Middlebury or KITTI scene of a dataset tree (``eval-stereo``, benches).

References
----------
.. [1] H. Hirschmüller, "Stereo processing by semiglobal matching and mutual information",
   IEEE Trans. Pattern Analysis and Machine Intelligence 30(2), 2008.
.. [2] I. J. Cox, S. L. Hingorani, S. B. Rao and B. M. Maggs, "A maximum likelihood stereo
   algorithm", Computer Vision and Image Understanding 63(3), 1996.
.. [3] S. Birchfield and C. Tomasi, "Depth discontinuities by pixel-to-pixel stereo", ICCV 1998.
.. [4] R. Zabih and J. Woodfill, "Non-parametric local transforms for computing visual
   correspondence", ECCV 1994.
.. [5] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
.. [6] "Stereo Calculation of Significant Points Using a FPGA".
.. [7] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "methods": ["MatcherSpec", "MATCHERS", "METHODS"],
    "dense": ["compute_disparity", "make_config"],
    "configs": ["PostConfig", "SADConfig", "CensusConfig", "SGMConfig", "MLDPConfig", "BTConfig",
                "ShiraiConfig", "OpenCVBMConfig", "OpenCVSGBMConfig"],
    "block": ["sad_cost_volume", "census_cost_volume", "census_pixel_cost", "bt_pixel_cost"],
    "sgm": ["sgm_aggregate_costs"],
    "mldp": ["mldp_tags"],
    "btdp": ["bt_scanline_dp"],
    "shirai": ["shirai_with_windows"],
    "sparse": ["SparseStereoConfig", "SparseMatches", "match_sparse"],
    "postprocess": ["left_right_check", "left_right_check_from_cost", "right_disparity_from_cost",
                    "wta_from_cost", "subpixel_offset", "remove_speckles", "fill_holes_background",
                    "median_filter_disparity"],
    "metrics": ["DisparityMetrics", "evaluate_disparity"],
    "dataset_eval": ["find_scenes", "evaluate_scenes", "mean_rows"],
}, submodules=["methods", "dense", "configs", "block", "sgm", "mldp", "btdp", "shirai", "opencv",
               "sparse", "postprocess", "metrics", "synthetic", "dataset_eval"])
