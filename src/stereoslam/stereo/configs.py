"""Frozen configuration dataclasses of the dense matchers, with the papers' defaults.

Every matcher config carries the optional post-processing steps (:class:`PostConfig` fields);
each step is off unless the method's paper uses it. ``compute_disparity(..., **params)``
overrides fields by name.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from stereoslam._validate import KERNEL_INT_MAX, check_bool, check_choice, check_float, check_int, check_odd
from stereoslam.errors import ConfigError

LR_MODES = ("none", "cost", "second-pass")
SUBPIXEL_MODES = ("none", "parabola", "equiangular")
FILL_MODES = ("none", "background")
#: ML-DP match costs: Kalomiros and Lygouras's eq. 3 or Cox et al.'s
MATCH_COSTS = ("kalomiros", "cox")


@dataclass(frozen=True)
class PostConfig:
    """Post-processing steps shared by all matchers, applied in this order.

    Attributes
    ----------
    uniqueness_ratio : int
        0..99; reject a pixel when another disparity more than 1 away costs less than
        ``best * 100 / (100 - ratio)`` (OpenCV's rule). Cost-volume methods only.
    subpixel : {"none", "parabola", "equiangular"}
        Subpixel refinement from the costs at ``d - 1, d, d + 1``. Cost-volume methods only.
    lr_check : {"none", "cost", "second-pass"}
        Left-right consistency. ``"cost"`` derives the right disparity from the left cost volume
        (cost-volume methods); ``"second-pass"`` matches the mirrored pair again (any method).
    lr_max_diff : float
        Largest accepted left-right disagreement, pixels.
    speckle_size : int
        Remove connected blobs of at most this many pixels (0 = off).
    speckle_range : float
        Neighbours closer than this (pixels) belong to the same blob.
    median : int
        Odd size of the NaN-aware median filter (1 = off).
    fill : {"none", "background"}
        Hole filling: ``"background"`` fills each invalid run with its smaller neighbour.
    """

    uniqueness_ratio: int = 0
    subpixel: str = "none"
    lr_check: str = "none"
    lr_max_diff: float = 1.0
    speckle_size: int = 0
    speckle_range: float = 2.0
    median: int = 1
    fill: str = "none"

    def __post_init__(self):
        check_int("uniqueness_ratio", self.uniqueness_ratio, 0, 99)
        check_choice("subpixel", self.subpixel, SUBPIXEL_MODES)
        check_choice("lr_check", self.lr_check, LR_MODES)
        check_choice("fill", self.fill, FILL_MODES)
        check_float("lr_max_diff", self.lr_max_diff, 0)
        check_int("speckle_size", self.speckle_size, 0, KERNEL_INT_MAX)
        check_float("speckle_range", self.speckle_range, 0)
        check_odd("median", self.median, 1, 15)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@dataclass(frozen=True)
class SADConfig(PostConfig):
    """Sum of absolute differences over a square window, winner-take-all.

    The dense matcher of Kalomiros and Lygouras's FPGA stereo sensor and of "Real-Time 3D
    Environment Perception: An Application for Small Humanoid Robots".

    Attributes
    ----------
    window : int
        Odd window side; "Real-Time 3D Environment Perception" uses 5x5 block matching with
        pixel-level refinement.
    prefilter : {"none", "xsobel"}
        ``"xsobel"`` matches OpenCV StereoBM's pre-filter (horizontal Sobel clipped to
        +-``prefilter_cap`` and shifted to 0..2*cap) instead of raw intensities.
    prefilter_cap : int
    """

    window: int = 5
    prefilter: str = "none"
    prefilter_cap: int = 31

    def __post_init__(self):
        super().__post_init__()
        check_odd("window", self.window, 1, 31)
        check_choice("prefilter", self.prefilter, ("none", "xsobel"))
        check_int("prefilter_cap", self.prefilter_cap, 1, 63)


@dataclass(frozen=True)
class CensusConfig(PostConfig):
    """Census transform (Zabih and Woodfill 1994) + Hamming distance, summed over a window,
    winner-take-all ("Stereo Calculation of Significant Points Using a FPGA").

    Attributes
    ----------
    census_window : (int, int)
        ``(width, height)`` of the census window (at most 64 bits; 9x7 = 62 bits).
    window : int
        Odd side of the square window the Hamming costs are summed over (1 = pixel-wise).
    """

    census_window: tuple = (9, 7)
    window: int = 5

    def __post_init__(self):
        super().__post_init__()
        from stereoslam.features.census import check_census_window

        object.__setattr__(self, "census_window", check_census_window(self.census_window, "census_window"))
        check_odd("window", self.window, 1, 31)


@dataclass(frozen=True)
class SGMConfig(PostConfig):
    """Semi-global matching (Hirschmüller 2008).

    Attributes
    ----------
    cost : {"census", "bt"}
        Pixel cost: census-Hamming (``census_window``) or Birchfield-Tomasi on intensities.
    census_window : (int, int)
    paths : {4, 8}
        Number of 1-D aggregation directions.
    P1, P2 : int
        Penalties for a disparity change of 1 and of more than 1 along a path, in cost units
        (census bits). For ``cost="bt"`` use larger values (e.g. 8 and 32 per pixel of window,
        as OpenCV does).
    adaptive_p2 : bool
        Hirschmüller's intensity-adapted penalty ``P2(p) = max(P1, floor(P2 / |I(p) - I(p - r)|))``
        (the denominator clamped to >= 1), so that disparity jumps are cheap at intensity edges.
    hv_weight : int
        1..4; with 8 paths, the weight of the horizontal and the vertical paths' costs in the sum
        ``S = sum_r w_r L_r`` (the diagonal ones weigh 1); ignored with 4 paths. 1 is
        Hirschmüller's plain sum. 1 and 2 run the fused vector sweep at the same cost; 3 and 4
        (whose sums would not fit its uint16 lanes) a plain-loop sweep of about 3x the time
        (:mod:`stereoslam.stereo._sgm_weighted_kernels`).

    border : {"extrapolate", "restrict"}
        The left band where a match can fall outside the right image (``x - d < 0``).
        ``"extrapolate"``: those disparities get the pixel cost ``border_cost``, a cost of "no
        evidence" (about that of a poor match) instead of the largest one, every pixel searches
        all disparities, and the paths carry the surface from the right into the band (a pixel
        whose match is outside the right image gets the disparity the smoothness term
        continues there; the cost-volume left-right check cannot test it and keeps it).
        ``"restrict"``: the largest cost there and a search over the disparities whose match
        lies inside the right image only.
    border_cost : int
        Pixel cost of the disparities outside the right image with ``border="extrapolate"``
        (census bits or BT grey levels; clipped to the cost's largest value).

    The defaults (census 7x7, 8 paths, P1 = 25, adaptive P2 = 600, horizontal and vertical
    paths weighted 2, uniqueness 4, parabola subpixel, left-right check from the aggregated
    costs with tolerance 2, speckle removal 50 px / 2 px and a 5x5 median) are chosen over all
    11 real development scenes together (the Middlebury 2001-2006 scenes and the KITTI 2015
    pair; mean bad-2.0 over all GT pixels, invalid = bad for the raw figure), never one: first
    the border cost (14 among 11, 14, 17, 20); then the census window (5x5 .. 9x7) x P1 (6-30)
    x P2 (150-900) x border cost 11/14/17; then uniqueness 0/3/4/5/10 x left-right tolerance
    1/2 x speckle 0/50/100 x speckle range 1/2/3; last the path weight and the median. The
    rule: the lowest raw figure whose filled mean stays within 0.1 of the best and where no
    scene's raw figure is more than 1 point worse than CNES Pandora's (its SGM example, ``bench
    stereo``). Measured (raw / filled mean %, KITTI filled bad-2.0 / filled D1 %):

    ======================================  ===============  ==============
    setting                                 11-scene mean    KITTI 2015
    ======================================  ===============  ==============
    census 9x7, P1 10, P2 250, uniq. 5      16.61 / 6.72
    weight 1, 3x3 median                    13.07 / 6.47     6.77 / 3.45
    weight 2, 3x3 median                    12.74 / 6.45     6.53 / 3.32
    weight 2, 5x5 median (default)          12.70 / 6.38     6.28 / 3.12
    OpenCV SGBM HH                                           6.42 / 3.15
    ======================================  ===============  ==============

    With the default every scene's raw figure is below Pandora's; MGM, 16 paths, other
    adaptive-P2 curves, census of a smoothed image, census plus gradient costs and other
    uniqueness / speckle / tolerance settings were worse or broke the rule. The Motorcycle
    pair, which the choice never saw, goes from 11.21 / 5.81 (weight 1, 3x3 median) to
    10.14 / 5.68 % raw / filled.
    """

    cost: str = "census"
    census_window: tuple = (7, 7)
    paths: int = 8
    P1: int = 25
    P2: int = 600
    adaptive_p2: bool = True
    hv_weight: int = 2
    uniqueness_ratio: int = 4
    subpixel: str = "parabola"
    lr_check: str = "cost"
    lr_max_diff: float = 2.0
    median: int = 5
    speckle_size: int = 50
    border: str = "extrapolate"
    border_cost: int = 14

    def __post_init__(self):
        super().__post_init__()
        check_choice("cost", self.cost, ("census", "bt"))
        check_choice("border", self.border, ("extrapolate", "restrict"))
        check_int("border_cost", self.border_cost, 0, 255)
        from stereoslam.features.census import check_census_window

        object.__setattr__(self, "census_window", check_census_window(self.census_window, "census_window"))
        check_choice("paths", self.paths, (4, 8))
        check_bool("adaptive_p2", self.adaptive_p2)
        # (2 * 4 + 2) * (255 + 4000) path-cost sums of one sweep still fit uint16
        check_int("hv_weight", self.hv_weight, 1, 4)
        check_int("P1", self.P1, 0, 4000)
        check_int("P2", self.P2, self.P1, 4000)


@dataclass(frozen=True)
class MLDPConfig(PostConfig):
    """Maximum-likelihood dynamic programming per scanline (Cox et al. 1996, as Kalomiros and Lygouras).

    Costs are integers in units of ``1 / cost_scale`` so that the DP, its 2-bit tags and the
    disparities are reproducible bit for bit (the hardware reference model relies on it):

    - match: ``s = min(cost_cap, round(cost_scale * (I_l - I_r)^2 / (k * sigma^2)))`` with
      ``k = 1`` for ``match_cost="kalomiros"`` (Kalomiros and Lygouras's eq. 3) or ``k = 4`` for
      ``"cox"``;
    - occlusion: ``occl = round(cost_scale * ln(p_detect * intensity_range /
      ((1 - p_detect) * sigma * sqrt(2 pi))))`` (Cox's derivation).

    Attributes
    ----------
    sigma : float
        Standard deviation of the pixel noise, grey levels. Cox's own values are not known; 6
        covers sensor noise plus the resampling error of fractional disparities (4 leaves 3 %
        of a slanted synthetic plane wrong by more than 1 px, 6 none of it).
    p_detect : float
        Probability that a pixel is visible in the other view (0 < P_D < 1).
    intensity_range : float
        Range phi of the intensities of unmatched pixels (256 for uint8).
    match_cost : {"kalomiros", "cox"}
    cost_scale : int
        Fixed-point scale of the costs.
    cost_cap : int
        Saturation of the match cost (hardware word width); 0 = no cap.
    """

    sigma: float = 6.0
    p_detect: float = 0.9
    intensity_range: float = 256.0
    match_cost: str = "kalomiros"
    cost_scale: int = 16
    cost_cap: int = 0

    def __post_init__(self):
        super().__post_init__()
        # a smaller sigma overflows the int64 match-cost table (cost_scale * 255^2 / sigma^2)
        check_float("sigma", self.sigma, 1e-3, 1000.0)
        check_float("p_detect", self.p_detect, 0, 1, lo_open=True, hi_open=True)
        check_float("intensity_range", self.intensity_range, 0, lo_open=True)
        check_choice("match_cost", self.match_cost, MATCH_COSTS)
        check_int("cost_scale", self.cost_scale, 1, 4096)
        check_int("cost_cap", self.cost_cap, 0, KERNEL_INT_MAX)

    @property
    def occlusion_cost(self) -> float:
        """Cox's occlusion cost ``ln(P_D phi / ((1 - P_D) sigma sqrt(2 pi)))`` (natural units)."""
        import math

        return math.log(
            self.p_detect * self.intensity_range / ((1.0 - self.p_detect) * self.sigma * math.sqrt(2 * math.pi))
        )


@dataclass(frozen=True)
class BTConfig(PostConfig):
    """Birchfield-Tomasi pixel-to-pixel DP (1998) with occlusion penalty and match reward.

    Attributes
    ----------
    occlusion_penalty : int
        kappa_occ, charged once per occlusion (a run of unmatched pixels).
    match_reward : int
        kappa_r, subtracted per matched pixel.
    edge_threshold : int
        A depth jump is allowed only where the 3-pixel intensity variation
        (max - min of I(x-1..x+1)) in the left scanline is at least this.
    propagate : bool
        Run the paper's postprocessing: reliable disparities are propagated along columns, then
        along rows, stopping at intensity edges.
    reliable_run : int
        A pixel is reliable when its vertical run of equal disparity is at least this long.
    propagation_edge : int
        Propagation stops where the intensity step to the next pixel is at least this.
    """

    occlusion_penalty: int = 25
    match_reward: int = 5
    edge_threshold: int = 5
    propagate: bool = True
    reliable_run: int = 15
    propagation_edge: int = 10

    def __post_init__(self):
        super().__post_init__()
        for name in ("occlusion_penalty", "match_reward", "edge_threshold", "reliable_run", "propagation_edge"):
            check_int(name, getattr(self, name), 0, KERNEL_INT_MAX)
        check_bool("propagate", self.propagate)


@dataclass(frozen=True)
class ShiraiConfig(PostConfig):
    """Variable-window correlation after Shirai: the window grows until the match is unambiguous.

    A match is unambiguous when every disparity whose mean absolute difference is within
    ``ambiguity_ratio`` of the best one lies within +-1 of the best disparity.

    Attributes
    ----------
    min_window, max_window : int
        Odd window sides; the paper's limit is 20 px, so the default largest window is 21
        (radius 10).
    window_step : int
        Even growth of the side per step.
    ambiguity_ratio : float
        Relative cost margin that separates the best match from the rest.
    max_mean_cost : float
        The best mean absolute difference must not exceed this (grey levels), else invalid.
    """

    min_window: int = 5
    max_window: int = 21
    window_step: int = 4
    ambiguity_ratio: float = 0.15
    max_mean_cost: float = 24.0

    def __post_init__(self):
        super().__post_init__()
        check_odd("min_window", self.min_window, 1, 41)
        check_odd("max_window", self.max_window, self.min_window, 41)
        if check_int("window_step", self.window_step, 2, 40) % 2:
            raise ConfigError(f"window_step must be an even integer in 2..40; got {self.window_step!r}")
        check_float("ambiguity_ratio", self.ambiguity_ratio, 0)
        check_float("max_mean_cost", self.max_mean_cost, 0, lo_open=True)


@dataclass(frozen=True)
class OpenCVBMConfig(PostConfig):
    """Adapter of ``cv2.StereoBM`` (OpenCV defaults except the block size)."""

    block_size: int = 9
    prefilter_cap: int = 31
    texture_threshold: int = 10
    cv_uniqueness_ratio: int = 15
    cv_speckle_window: int = 0
    cv_speckle_range: int = 0
    disp12_max_diff: int = -1

    def __post_init__(self):
        super().__post_init__()
        # OpenCV's documented ranges (StereoBM::compute raises outside them)
        check_odd("block_size", self.block_size, 5, 255)
        check_int("prefilter_cap", self.prefilter_cap, 1, 63)
        check_int("texture_threshold", self.texture_threshold, 0, KERNEL_INT_MAX)
        _check_cv_common(self)


@dataclass(frozen=True)
class OpenCVSGBMConfig(PostConfig):
    """Adapter of ``cv2.StereoSGBM``; ``P1``/``P2`` default to 8 and 32 times ``block_size**2``."""

    mode: str = "3way"
    block_size: int = 5
    P1: int | None = None
    P2: int | None = None
    cv_uniqueness_ratio: int = 10
    cv_speckle_window: int = 100
    cv_speckle_range: int = 2
    disp12_max_diff: int = 1
    prefilter_cap: int = 63

    def __post_init__(self):
        super().__post_init__()
        check_choice("mode", self.mode, ("sgbm", "hh", "3way", "hh4"))
        check_odd("block_size", self.block_size, 1, 31)
        # costs are 16-bit in OpenCV; it needs P2 > P1 (it silently raises P2 to P1 + 1 otherwise)
        if self.P1 is not None:
            check_int("P1", self.P1, 0, 32766)
        if self.P2 is not None:
            check_int("P2", self.P2, 1, 32767)
        P1, P2 = self.penalties
        if P2 <= P1:
            raise ConfigError(f"P2 must be greater than P1; got P1={P1} and P2={P2} (defaults: 8 and 32 "
                              f"times block_size**2)")
        check_int("prefilter_cap", self.prefilter_cap, 1, 63)
        _check_cv_common(self)

    @property
    def penalties(self) -> tuple[int, int]:
        """``(P1, P2)`` as OpenCV gets them: the fields, or 8 and 32 times ``block_size**2``."""
        bs = self.block_size
        return (8 * bs * bs if self.P1 is None else self.P1), (32 * bs * bs if self.P2 is None else self.P2)


def _check_cv_common(cfg) -> None:
    """The fields both OpenCV adapters pass straight to OpenCV's ``int`` setters."""
    check_int("cv_uniqueness_ratio (percent)", cfg.cv_uniqueness_ratio, 0, 100)
    check_int("cv_speckle_window (pixels)", cfg.cv_speckle_window, 0, KERNEL_INT_MAX)
    # OpenCV multiplies the range by 16 (its fixed-point disparity) in an int
    check_int("cv_speckle_range", cfg.cv_speckle_range, 0, KERNEL_INT_MAX // 16)
    check_int("disp12_max_diff (-1: off)", cfg.disp12_max_diff, -1, KERNEL_INT_MAX)

