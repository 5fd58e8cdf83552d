"""Corner detectors (Prewitt-AND, Harris-Stephens, Shi-Tomasi), non-maximum suppression, census descriptors."""

from stereoslam.features.consistency import ConsistencyResult, check_feature_consistency
from stereoslam.features.detect import DETECTORS, detect_corners, make_config
from stereoslam.features.harris import HarrisConfig, detect_harris, harris_response
from stereoslam.features.prewitt import (
    PrewittConfig,
    PrewittCornerMaps,
    detect_prewitt,
    prewitt_corner_maps,
    thin_corner_map,
)
from stereoslam.features.shi_tomasi import ShiTomasiConfig, detect_shi_tomasi, min_eigenvalue_map
from stereoslam.features.types import Features

__all__ = [
    "DETECTORS",
    "ConsistencyResult",
    "Features",
    "HarrisConfig",
    "PrewittConfig",
    "PrewittCornerMaps",
    "ShiTomasiConfig",
    "check_feature_consistency",
    "detect_corners",
    "detect_harris",
    "detect_prewitt",
    "detect_shi_tomasi",
    "harris_response",
    "make_config",
    "min_eigenvalue_map",
    "prewitt_corner_maps",
    "thin_corner_map",
]
