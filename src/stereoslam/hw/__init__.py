"""Hardware-faithful streaming models: line buffers, fixed point, resource estimates, HDL vectors.

The source papers built pixel pipelines in FPGAs and checked them against a software reference
model. This package is that model, bit-identical to the frame APIs of :mod:`stereoslam.stereo`,
:mod:`stereoslam.features` and :mod:`stereoslam.robocup` on the same configuration (each block
config's ``frame_config()`` returns the equivalent frame-API config):

- :mod:`.stream`: the block protocol (feed a row or one pixel per clock, get output rows or
  pixels with the hardware's latency), :class:`~.stream.LineBuffer`, window generators
  (:class:`~.stream.WindowStage`), :class:`~.stream.BlockChain`, :class:`~.stream.Parallel`,
  :class:`~.stream.RowStage`;
- :mod:`.fixed_point`: register formats with saturation or wrap, overflow counters;
- blocks: :mod:`.sad` (D parallel SAD PEs + winner-take-all, Kalomiros and Lygouras),
  :mod:`.census` ("Stereo Calculation of Significant Points Using a FPGA"), :mod:`.prewitt` (AND
  corners + thinning passes, Kalomiros and Lygouras), :mod:`.harris` (three window generators,
  float or fixed point, ChipVision2), :mod:`.mldp` (tag RAM D x N x 2 bits and row backtracking,
  Kalomiros and Lygouras), :mod:`.colour` (hue -> class -> majority -> ball/line finders ->
  FIFO + CAM transition stereo, ChipVision2);
- :mod:`.resources`: memory bits, operators, logic elements, latency, frames/s, with the papers'
  figures; :mod:`.vectors`: ``$readmemh`` files, manifest and a clock-by-clock golden model;
  :mod:`.registry`: the blocks by name.

Disparity ranges are the project's: ``min_disparity <= d < max_disparity`` (``max_disparity``
exclusive, as :func:`stereoslam.stereo.compute_disparity`); a stereo block's ``num_disparities``
(``D``, its number of processing elements) is derived from them.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
.. [2] "Stereo Calculation of Significant Points Using a FPGA".
.. [3] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".

Examples
--------
>>> import numpy as np
>>> from stereoslam.hw import SADBlock, SADBlockConfig
>>> rng = np.random.default_rng(0)
>>> right = rng.integers(0, 256, (8, 32), dtype=np.uint8)
>>> left = np.roll(right, 3, axis=1)
>>> blk = SADBlock(32, 8, SADBlockConfig(min_disparity=0, max_disparity=8, window=3))
>>> blk.config.num_disparities
8
>>> [len(blk.feed_row(left[y], right[y])) for y in range(8)]  # one row of latency, flush at the end
[0, 1, 1, 1, 1, 1, 1, 2]
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "stream": ["BORDER_MODES", "BlockChain", "LineBuffer", "Parallel", "RowStage", "StreamBlock", "WindowStage",
               "border_index", "check_geometry"],
    "fixed_point": ["FixedFormat", "OverflowCounter", "bits_for_signed", "bits_for_unsigned"],
    "sad": ["SADBlock", "SADBlockConfig"],
    "census": ["CensusBlock", "CensusBlockConfig", "CensusTransformStage", "HammingStage"],
    "mldp": ["MLDPBlock", "MLDPBlockConfig"],
    "prewitt": ["PrewittBlock", "PrewittBlockConfig", "PrewittAndStage", "ThinningStage"],
    "harris": ["HarrisBlock", "HarrisBlockConfig", "HarrisResponseBlock", "fixed_point_error", "quantized_weights"],
    "colour": ["CamTransitionStereo", "ClassBlock", "ColourConfig", "ColourPipeline", "pack_rgb"],
    "resources": ["BLOCKS", "KALOMIROS_LYGOURAS", "ResourceEstimate", "estimate", "estimate_census",
                  "estimate_colour", "estimate_harris", "estimate_mldp", "estimate_prewitt", "estimate_sad",
                  "kalomiros_lygouras_system"],
    "registry": ["BlockSpec", "block_names", "get_spec", "make_block"],
    "vectors": ["GoldenModel", "read_memh", "read_vectors", "write_memh", "write_vectors"],
}, submodules=["stream", "fixed_point", "sad", "census", "mldp", "prewitt", "harris", "colour", "resources",
               "registry", "vectors"])
