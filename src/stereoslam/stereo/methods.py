"""The table of dense matchers: one :class:`MatcherSpec` per ``method`` name.

:func:`stereoslam.stereo.compute_disparity`, :func:`stereoslam.stereo.make_config`, the CLI's
``--method``, the demo and the stereo benchmark all read :data:`MATCHERS`. A new matcher is one
config class in :mod:`.configs`, one private kernel function ``_match_x(L, R, dmin, dmax, cfg)``
taking validated C-contiguous uint8 images and the half-open range ``[dmin, dmax)``, and one row
here.

Nothing heavy is imported here: a spec names its kernel as ``"module:function"``, imported on
first use (:meth:`MatcherSpec.matcher`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from stereoslam.errors import ConfigError
from stereoslam.stereo import configs as C

__all__ = ["MatcherSpec", "MATCHERS", "METHODS", "describe_methods"]


@dataclass(frozen=True)
class MatcherSpec:
    """One dense matcher.

    Attributes
    ----------
    name : str
        The ``method`` string of :func:`~stereoslam.stereo.compute_disparity`.
    config : type
        Its frozen config dataclass (paper defaults).
    kernel : str
        ``"module:function"`` of the private matcher ``fn(L, R, dmin, dmax, cfg) -> (H, W)
        float32`` on validated uint8 images.
    margin : callable
        ``margin(cfg) -> int``: rows/columns of context a pixel's result depends on (window
        radius plus slack), used to crop around a ``roi``.
    description : str
        One line naming the method and the paper it follows.
    cost_volume : bool
        The kernel keeps a cost volume, so ``uniqueness_ratio`` and ``lr_check="cost"`` apply.
    subpixel : bool
        The kernel refines disparities to subpixel (``subpixel="parabola"/"equiangular"``).
    external : bool
        A library's own matcher (OpenCV) with its own uniqueness, subpixel and left-right check.
    """

    name: str
    config: type
    kernel: str
    margin: Callable[[object], int]
    description: str
    cost_volume: bool = False
    subpixel: bool = False
    external: bool = False

    def matcher(self) -> Callable:
        """The kernel function (imported on first use).

        Returns
        -------
        callable
            ``fn(L, R, dmin, dmax, cfg) -> (H, W) float32`` on validated uint8 images.
        """
        module, function = self.kernel.split(":")
        return getattr(importlib.import_module(module), function)

    def check_post(self, cfg) -> None:
        """Raise :class:`~stereoslam.errors.ConfigError` for post-processing the method lacks."""
        if self.external:
            if cfg.lr_check == "cost" or cfg.uniqueness_ratio or cfg.subpixel != "none":
                raise ConfigError(
                    f"method {self.name!r} applies OpenCV's own uniqueness/subpixel/LR check; set them with "
                    f"cv_uniqueness_ratio and disp12_max_diff (lr_check='second-pass' is available)"
                )
            return
        if not self.cost_volume and (cfg.lr_check == "cost" or cfg.uniqueness_ratio):
            raise ConfigError(
                f"method {self.name!r} keeps no cost volume: uniqueness_ratio and lr_check='cost' "
                f"are not available (use lr_check='second-pass')"
            )
        if not self.subpixel and cfg.subpixel != "none":
            raise ConfigError(f"method {self.name!r} has no subpixel refinement; use subpixel='none'")


def _margin_sad(cfg) -> int:
    return cfg.window // 2 + cfg.median // 2 + 1


def _margin_census(cfg) -> int:
    return cfg.window // 2 + max(cfg.census_window) // 2 + cfg.median // 2 + 1


def _margin_sgm(cfg) -> int:
    return 24 + max(cfg.census_window) // 2 + cfg.median // 2


def _margin_scanline_dp(cfg) -> int:
    return 8 + cfg.median // 2


def _margin_shirai(cfg) -> int:
    return cfg.max_window // 2 + cfg.median // 2 + 1


def _margin_opencv_bm(cfg) -> int:
    return cfg.block_size + 16  # OpenCV rounds the range up to a multiple of 16


def _margin_opencv_sgbm(cfg) -> int:
    return cfg.block_size // 2 + 24


_S = "stereoslam.stereo."

#: Every dense matcher by ``method`` name, in the order the CLI and the reports list them.
MATCHERS: dict[str, MatcherSpec] = {s.name: s for s in (
    MatcherSpec("sad", C.SADConfig, _S + "block:_match_sad", margin=_margin_sad, cost_volume=True, subpixel=True,
                description="integer SAD over a square window, winner-take-all (Kalomiros and Lygouras; "
                "'Real-Time 3D Environment Perception: An Application for Small Humanoid Robots')"),
    MatcherSpec("census", C.CensusConfig, _S + "block:_match_census", margin=_margin_census, cost_volume=True,
                subpixel=True, description="census transform (Zabih and Woodfill 1994) + Hamming distance summed "
                "over a window, winner-take-all ('Stereo Calculation of Significant Points Using a FPGA')"),
    MatcherSpec("sgm", C.SGMConfig, _S + "sgm:_match_sgm", margin=_margin_sgm, cost_volume=True, subpixel=True,
                description="semi-global matching, census or Birchfield-Tomasi costs, 4 or 8 paths "
                "(Hirschmüller 2008)"),
    MatcherSpec("mldp", C.MLDPConfig, _S + "mldp:_match_mldp", margin=_margin_scanline_dp,
                description="maximum-likelihood scanline DP with 2-bit tags (Cox et al. 1996, as Kalomiros and "
                "Lygouras build it in hardware)"),
    MatcherSpec("bt", C.BTConfig, _S + "btdp:_match_bt", margin=_margin_scanline_dp,
                description="Birchfield-Tomasi pixel-to-pixel DP with its column/row propagation (Birchfield and "
                "Tomasi 1998)"),
    MatcherSpec("shirai", C.ShiraiConfig, _S + "shirai:_match_shirai", margin=_margin_shirai, subpixel=True,
                description="variable-window correlation grown until unambiguous (after Shirai, as in 'Real-Time "
                "3D Environment Perception: An Application for Small Humanoid Robots')"),
    MatcherSpec("opencv-bm", C.OpenCVBMConfig, _S + "opencv:_match_opencv_bm", margin=_margin_opencv_bm,
                external=True, description="OpenCV's StereoBM block matcher (the peer of sad/census)"),
    MatcherSpec("opencv-sgbm", C.OpenCVSGBMConfig, _S + "opencv:_match_opencv_sgbm", margin=_margin_opencv_sgbm,
                external=True, description="OpenCV's StereoSGBM, semi-global block matching (the peer of sgm)"),
)}

#: The ``method`` names of :func:`~stereoslam.stereo.compute_disparity`.
METHODS: tuple[str, ...] = tuple(MATCHERS)


def describe_methods() -> str:
    """The method table as text, for help texts.

    Returns
    -------
    str
        One line per method, ``name: description``.
    """
    return "\n".join(f"{s.name}: {s.description}" for s in MATCHERS.values())
