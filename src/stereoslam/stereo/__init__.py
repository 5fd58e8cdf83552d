"""Dense and sparse stereo matching, left-right checks, subpixel refinement, hole filling, metrics.

Dense matching goes through one call, :func:`compute_disparity` (methods ``"sad"``,
``"census"``, ``"sgm"``, ``"mldp"``, ``"bt"``, ``"shirai"``, ``"opencv-bm"``,
``"opencv-sgbm"``), each method with a frozen config of paper defaults. Disparity is
left-referenced (``x_right = x_left - d``), float32, NaN where invalid.
"""

from stereoslam.stereo.block import census_cost_volume, sad_cost_volume
from stereoslam.stereo.configs import (
    BTConfig,
    CensusConfig,
    MLDPConfig,
    OpenCVBMConfig,
    OpenCVSGBMConfig,
    PostConfig,
    SADConfig,
    SGMConfig,
    ShiraiConfig,
)
from stereoslam.stereo.dense import METHODS, compute_disparity, make_config
from stereoslam.stereo.mldp import mldp_tags
from stereoslam.stereo.postprocess import (
    fill_holes_background,
    left_right_check,
    left_right_check_from_cost,
    median_filter_disparity,
    remove_speckles,
    right_disparity_from_cost,
    subpixel_offset,
    wta_from_cost,
)

__all__ = [
    "compute_disparity",
    "make_config",
    "METHODS",
    "PostConfig",
    "SADConfig",
    "CensusConfig",
    "SGMConfig",
    "MLDPConfig",
    "BTConfig",
    "ShiraiConfig",
    "OpenCVBMConfig",
    "OpenCVSGBMConfig",
    "sad_cost_volume",
    "census_cost_volume",
    "mldp_tags",
    "left_right_check",
    "left_right_check_from_cost",
    "right_disparity_from_cost",
    "wta_from_cost",
    "subpixel_offset",
    "remove_speckles",
    "fill_holes_background",
    "median_filter_disparity",
]
