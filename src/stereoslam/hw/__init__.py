"""Hardware-faithful streaming models: line buffers, fixed point, resource estimates, HDL vectors.

The seed papers built pixel pipelines in FPGAs and checked them against a software reference
model. This package is that model, bit-identical to the frame APIs of :mod:`stereoslam.stereo`,
:mod:`stereoslam.features` and :mod:`stereoslam.robocup` on the same configuration:

- :mod:`.stream`: the block protocol (feed a row or one pixel per clock, get output rows or
  pixels with the hardware's latency), :class:`~.stream.LineBuffer`, window generators
  (:class:`~.stream.WindowStage`), :class:`~.stream.Pipeline`, :class:`~.stream.Parallel`,
  :class:`~.stream.RowStage`;
- :mod:`.fixed_point`: register formats with saturation or wrap, overflow counters;
- blocks: :mod:`.sad` (D parallel SAD PEs + winner-take-all, seed 000), :mod:`.census`
  (seed 001), :mod:`.prewitt` (AND corners + thinning passes, seed 000), :mod:`.harris` (three
  window generators, float or fixed point, seed 002), :mod:`.mldp` (tag RAM D x N x 2 bits and
  row backtracking, seed 000), :mod:`.colour` (hue -> class -> majority -> ball/line finders ->
  FIFO + CAM transition stereo, seed 002);
- :mod:`.resources`: memory bits, operators, logic elements, latency, frames/s, with the papers'
  figures; :mod:`.vectors`: ``$readmemh`` files, manifest and a clock-by-clock golden model;
  :mod:`.registry`: the blocks by name.

Examples
--------
>>> import numpy as np
>>> from stereoslam.hw.sad import SADBlock, SADConfig
>>> rng = np.random.default_rng(0)
>>> right = rng.integers(0, 256, (8, 32), dtype=np.uint8)
>>> left = np.roll(right, 3, axis=1)
>>> blk = SADBlock(32, 8, SADConfig(num_disparities=8, window=3))
>>> [len(blk.feed_row(left[y], right[y])) for y in range(8)]  # one row of latency, flush at the end
[0, 1, 1, 1, 1, 1, 1, 2]
"""
