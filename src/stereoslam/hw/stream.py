"""The streaming block protocol: line buffers, window generators, row and pixel feeding.

A hardware image pipeline sees one pixel per clock in raster order. A stage that looks at a
``(2·ry+1) x (2·rx+1)`` window keeps ``2·ry`` previous rows in line buffers (block RAM) and the
current window in shift registers; its output for pixel ``(x, y)`` is complete once pixel
``(x + rx, y + ry)`` has arrived, so it lags the input by ``ry`` rows and ``rx`` columns.
Pixels outside the frame are produced by border logic (row/column counters), the same way for
every stage: ``"constant"`` (a fixed value, zero padding by default), ``"replicate"`` (edge
pixel repeated), ``"reflect101"`` (``-1 -> 1``, OpenCV's default) or ``"reflect"``
(``-1 -> 0``). At the end of a frame the last ``ry`` output rows are flushed during vertical
blanking.

:class:`WindowStage` is the base of every windowed block. It can be fed

* one row at a time, :meth:`StreamBlock.feed_row` -> list of finished output rows, or
* one pixel (one clock) at a time, :meth:`StreamBlock.feed_pixel` -> list of finished output
  pixels in raster order,

and holds only ``2·ry+1`` rows per input, never the frame. Both feeds give the same output.
:class:`BlockChain` chains stages: the output stream of one is the input stream of the next, so
latencies add up. :class:`RowStage` models stages that need a whole row before answering (the
ML-DP backtracking), with a latency of one row.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator

import numpy as np

from stereoslam._validate import check_choice, check_int, check_odd
from stereoslam.errors import ConfigError, InputError

BORDER_MODES = ("constant", "replicate", "reflect101", "reflect")


def border_index(i: int, n: int, mode: str) -> int:
    """Index into ``[0, n)`` that a border mode reads for position ``i``; ``-1`` = constant.

    Parameters
    ----------
    i : int
        Position, possibly outside ``[0, n)`` by at most ``n - 1``.
    n : int
        Length of the axis.
    mode : str
        One of :data:`BORDER_MODES`.

    Returns
    -------
    int
        An index in ``[0, n)``, or -1 (the constant value) for ``"constant"`` outside the axis.
    """
    if 0 <= i < n:
        return i
    if mode == "constant":
        return -1
    if mode == "replicate":
        return 0 if i < 0 else n - 1
    if mode == "reflect101":
        j = -i if i < 0 else 2 * (n - 1) - i
    elif mode == "reflect":
        j = -i - 1 if i < 0 else 2 * n - 1 - i
    else:
        raise ConfigError(f"border must be one of {BORDER_MODES}; got {mode!r}")
    return min(max(j, 0), n - 1)


def check_geometry(width: int, height: int, win_h: int, win_w: int, what: str = "window") -> None:
    """Reject frame sizes a window does not fit in, with the reason.

    Parameters
    ----------
    width, height : int
        Frame size, >= 1.
    win_h, win_w : int
        Odd window size.
    what : str
        Name of the window in messages.

    Raises
    ------
    ConfigError
        A non-positive size, an even window or a window larger than the frame.
    """
    for name, v in (("width", width), ("height", height)):
        check_int(name, v, 1)
    for name, v in (("window height", win_h), ("window width", win_w)):
        check_odd(f"{what} {name}", v, 1)
    if win_w > width or win_h > height:
        raise ConfigError(
            f"{what} {win_w}x{win_h} (w x h) is larger than the image {width}x{height}; "
            f"expected a window that fits inside the frame"
        )


def _check_row(row, width: int, dtype) -> np.ndarray:
    """A row of ``width`` values whose dtype casts safely to the line buffer's ``dtype``."""
    r = np.asarray(row)
    if r.shape != (width,):
        raise InputError(f"expected a row of {width} pixels; got shape {r.shape}")
    if not np.can_cast(r.dtype, dtype, casting="safe"):
        raise InputError(f"expected a row of {np.dtype(dtype)} values; got {r.dtype}")
    return r


def _items(result) -> list:
    """Pixel items of a computed row segment: scalars, or tuples for multi-channel rows."""
    if isinstance(result, tuple):
        return list(zip(*(np.asarray(c).tolist() for c in result), strict=True))
    return np.asarray(result).tolist()


class LineBuffer:
    """A circular buffer of the last ``n_lines`` rows, as a bank of block-RAM line buffers.

    Parameters
    ----------
    width : int
        Stored row length (padded length for a window stage).
    n_lines : int
        Rows kept.
    dtype : numpy dtype
        Pixel type.
    """

    def __init__(self, width: int, n_lines: int, dtype=np.uint8):
        if n_lines < 1 or width < 1:
            raise ConfigError(f"a line buffer needs width >= 1 and n_lines >= 1; got {width}, {n_lines}")
        self.width = int(width)
        self.n_lines = int(n_lines)
        self.data = np.zeros((self.n_lines, self.width), dtype=dtype)

    def slot(self, row: int) -> np.ndarray:
        """The storage row that holds image row ``row`` (a view)."""
        return self.data[row % self.n_lines]

    def gather(self, rows: Iterable[int], fill=0) -> np.ndarray:
        """Stack image rows ``rows`` (``-1`` = a row of ``fill``) as ``(len(rows), width)``."""
        rows = list(rows)
        out = np.empty((len(rows), self.width), dtype=self.data.dtype)
        for k, r in enumerate(rows):
            if r < 0:
                out[k] = fill
            else:
                out[k] = self.data[r % self.n_lines]
        return out

    @property
    def nbytes(self) -> int:
        return int(self.data.nbytes)


class StreamBlock(ABC):
    """A block of the pipeline: fed rows or pixels of ``n_inputs`` synchronous streams.

    Attributes
    ----------
    width, height : int
        Frame size of the input streams.
    out_width, out_height : int
        Frame size of the output stream (equal to the input for windowed stages).
    latency_rows : int
        Output rows lag input rows by this many.
    latency_cols : int
        Within a row, output pixel ``x`` is ready when input pixel ``x + latency_cols`` arrives.
    """

    n_inputs: int = 1
    n_outputs: int = 1
    width: int
    height: int
    latency_rows: int = 0
    latency_cols: int = 0
    out_dtype = np.int64

    @property
    def out_width(self) -> int:
        return self.width

    @property
    def out_height(self) -> int:
        return self.height

    @property
    def latency_clocks(self) -> int:
        """Clocks from the arrival of input pixel (x, y) to the output of pixel (x, y), at one
        pixel per clock and no blanking, not counting register stages inside the datapath."""
        return self.latency_rows * self.width + self.latency_cols

    @abstractmethod
    def reset(self) -> None:
        """Forget the current frame (start of frame)."""

    @abstractmethod
    def feed_row(self, *rows: np.ndarray) -> list[np.ndarray]:
        """Push one row of each input; return the output rows finished by it (maybe none)."""

    @abstractmethod
    def feed_pixel(self, *values) -> list:
        """Push one pixel of each input (one clock); return finished output pixels in order."""

    def _check_frames(self, frames) -> list[np.ndarray]:
        if len(frames) != self.n_inputs:
            raise InputError(f"{type(self).__name__} takes {self.n_inputs} input frame(s); got {len(frames)}")
        out = []
        for f in frames:
            f = np.asarray(f)
            if f.shape[:2] != (self.height, self.width):
                raise InputError(
                    f"{type(self).__name__} was configured for {self.width}x{self.height} frames; "
                    f"got an array of shape {f.shape}"
                )
            out.append(f)
        return out

    def run(self, *frames: np.ndarray) -> np.ndarray:
        """Stream whole frames through row by row and stack the output rows."""
        frames = self._check_frames(frames)
        self.reset()
        rows = []
        for y in range(self.height):
            rows.extend(self.feed_row(*(f[y] for f in frames)))
        return self._stack(rows)

    def run_pixels(self, *frames: np.ndarray) -> np.ndarray:
        """Stream whole frames through pixel by pixel (one clock each) and stack the output."""
        frames = self._check_frames(frames)
        self.reset()
        out = []
        for y in range(self.height):
            rows_y = [f[y] for f in frames]
            for x in range(self.width):
                out.extend(self.feed_pixel(*(r[x] for r in rows_y)))
        shape = (self.out_height, self.out_width)
        if out and isinstance(out[0], tuple):
            chans = zip(*out, strict=True)
            return tuple(np.asarray(c, dtype=self.out_dtype).reshape(shape) for c in chans)
        return np.asarray(out, dtype=self.out_dtype).reshape(shape)

    def stream(self, rows: Iterable) -> Iterator[np.ndarray]:
        """Generator form: consume an iterable of rows (tuples of rows for several inputs)
        and yield output rows as they finish; holds no more than the line buffers."""
        self.reset()
        for item in rows:
            item = item if isinstance(item, tuple) else (item,)
            yield from self.feed_row(*item)

    def _stack(self, rows: list):
        if len(rows) != self.out_height:
            raise AssertionError(f"{type(self).__name__} emitted {len(rows)} rows; expected {self.out_height}")
        if rows and isinstance(rows[0], tuple):
            return tuple(np.stack(ch).astype(self.out_dtype, copy=False) for ch in zip(*rows, strict=True))
        return np.stack(rows).astype(self.out_dtype, copy=False)

    @property
    def buffer_bytes(self) -> int:
        """Bytes of state held (line buffers, RAMs); the model's memory footprint."""
        return 0


class WindowStage(StreamBlock):
    """Base of a stage computing each output pixel from a window around it.

    Subclasses set the geometry in ``__init__`` (call :meth:`_setup`) and implement
    :meth:`compute`, which gets the padded window rows of every input for output row ``yo``
    and returns output pixels ``x0 .. x1-1``.

    Parameters (of :meth:`_setup`)
    ----------
    width, height : int
        Frame size.
    win_h, win_w : int
        Odd window size.
    border : str
        Border mode, one of :data:`BORDER_MODES`.
    cval : int
        Value outside the frame for ``"constant"``.
    in_dtypes : tuple of numpy dtypes
        Pixel type of each input.
    """

    def _setup(self, width, height, win_h, win_w, border="constant", cval=0, in_dtypes=(np.uint8,)):
        check_geometry(width, height, win_h, win_w, what=f"{type(self).__name__} window")
        check_choice("border", border, BORDER_MODES)
        self.width, self.height = int(width), int(height)
        self.win_h, self.win_w = int(win_h), int(win_w)
        self.ry, self.rx = self.win_h // 2, self.win_w // 2
        self.border, self.cval = border, cval
        self.n_inputs = len(in_dtypes)
        self.in_dtypes = tuple(np.dtype(d) for d in in_dtypes)
        self.latency_rows, self.latency_cols = self.ry, self.rx
        pw = self.width + 2 * self.rx
        self._buffers = [LineBuffer(pw, self.win_h, d) for d in self.in_dtypes]
        self._col_map = np.array(
            [border_index(i - self.rx, self.width, border) for i in range(pw)], dtype=np.int64
        )
        self.reset()

    def reset(self) -> None:
        self._y = 0
        self._x = 0
        for b in self._buffers:
            b.data[...] = self.cval
        counter = self.__dict__.get("overflows")
        if counter is not None:  # overflow counts are per frame
            counter.reset()

    @property
    def buffer_bytes(self) -> int:
        return sum(b.nbytes for b in self._buffers)

    # -- padding helpers -------------------------------------------------------------------
    def _pad_left(self, row: np.ndarray) -> None:
        for i in range(self.rx):
            j = self._col_map[i]
            row[i] = self.cval if j < 0 else row[self.rx + j]

    def _pad_right(self, row: np.ndarray) -> None:
        for i in range(self.rx + self.width, self.width + 2 * self.rx):
            j = self._col_map[i]
            row[i] = self.cval if j < 0 else row[self.rx + j]

    def _rows_for(self, yo: int) -> list[int]:
        return [border_index(yo + k, self.height, self.border) for k in range(-self.ry, self.ry + 1)]

    def window_rows(self, yo: int) -> tuple[np.ndarray, ...]:
        """Padded window rows ``(win_h, width + 2·rx)`` of every input for output row ``yo``."""
        rows = self._rows_for(yo)
        return tuple(b.gather(rows, self.cval) for b in self._buffers)

    @abstractmethod
    def compute(self, stacks: tuple[np.ndarray, ...], yo: int, x0: int, x1: int) -> np.ndarray:
        """Output pixels ``x0..x1-1`` of row ``yo`` from the padded window rows.

        Column ``x`` of the image is column ``x + rx`` of each stack; in pixel mode only
        columns up to ``x1 - 1 + 2·rx`` of the newest row are filled.
        """

    def _row(self, yo: int):
        return self.compute(self.window_rows(yo), yo, 0, self.width)

    # -- row protocol ----------------------------------------------------------------------
    def feed_row(self, *rows):
        if len(rows) != self.n_inputs:
            raise InputError(f"{type(self).__name__} takes {self.n_inputs} row(s) per call; got {len(rows)}")
        if self._y >= self.height:
            raise InputError(f"frame already complete ({self.height} rows); call reset() first")
        if self._x != 0:
            raise InputError("cannot feed a row in the middle of a pixel-fed row")
        y = self._y
        for b, r in zip(self._buffers, rows, strict=True):
            r = _check_row(r, self.width, b.data.dtype)
            dst = b.slot(y)
            dst[self.rx : self.rx + self.width] = r
            self._pad_left(dst)
            self._pad_right(dst)
        self._y += 1
        out = []
        if y >= self.ry:
            out.append(self._row(y - self.ry))
        if y == self.height - 1:
            out.extend(self._row(yo) for yo in range(self.height - self.ry, self.height))
        return out

    # -- pixel protocol --------------------------------------------------------------------
    def feed_pixel(self, *values):
        if len(values) != self.n_inputs:
            raise InputError(f"{type(self).__name__} takes {self.n_inputs} value(s) per clock; got {len(values)}")
        if self._y >= self.height:
            raise InputError(f"frame already complete ({self.height} rows); call reset() first")
        y, x = self._y, self._x
        for b, v in zip(self._buffers, values, strict=True):
            dst = b.slot(y)
            dst[self.rx + x] = v
            if x == min(self.rx, self.width - 1):
                self._pad_left(dst)
            if x == self.width - 1:
                self._pad_right(dst)
        out: list = []
        if y >= self.ry:
            yo = y - self.ry
            stacks = None
            if x >= self.rx:
                stacks = self.window_rows(yo)
                out.extend(_items(self.compute(stacks, yo, x - self.rx, x - self.rx + 1)))
            if x == self.width - 1 and self.rx > 0:
                stacks = self.window_rows(yo)
                out.extend(_items(self.compute(stacks, yo, self.width - self.rx, self.width)))
        self._x += 1
        if self._x == self.width:
            self._x = 0
            self._y += 1
            if y == self.height - 1:
                for yo in range(self.height - self.ry, self.height):
                    out.extend(_items(self._row(yo)))
        return out


class BlockChain(StreamBlock):
    """Stages in series; the first may take several inputs, the others take one.

    The output stream of stage ``k`` is the input of stage ``k+1``, in row or pixel protocol.
    (Not to be confused with :class:`stereoslam.pipeline.runner.Pipeline`, which runs frame-level
    stages on a frame source.)

    Parameters
    ----------
    stages : list of StreamBlock
        In stream order; each stage's input size and count must match the previous one's output.
    """

    def __init__(self, stages: list[StreamBlock]):
        if not stages:
            raise ConfigError("a block chain needs at least one stage")
        for a, b in zip(stages, stages[1:], strict=False):
            if b.n_inputs != a.n_outputs or (b.width, b.height) != (a.out_width, a.out_height):
                raise ConfigError(
                    f"stage {type(b).__name__} ({b.width}x{b.height}, {b.n_inputs} inputs) cannot follow "
                    f"{type(a).__name__} (output {a.out_width}x{a.out_height})"
                )
        self.stages = list(stages)
        self.n_inputs = stages[0].n_inputs
        self.n_outputs = stages[-1].n_outputs
        self.width, self.height = stages[0].width, stages[0].height
        self.out_dtype = stages[-1].out_dtype
        self.latency_rows = sum(s.latency_rows for s in stages)
        self.latency_cols = sum(s.latency_cols for s in stages)

    @property
    def out_width(self) -> int:
        return self.stages[-1].out_width

    @property
    def out_height(self) -> int:
        return self.stages[-1].out_height

    @property
    def latency_clocks(self) -> int:
        return sum(s.latency_clocks for s in self.stages)

    @property
    def buffer_bytes(self) -> int:
        return sum(s.buffer_bytes for s in self.stages)

    def reset(self) -> None:
        for s in self.stages:
            s.reset()

    def feed_row(self, *rows):
        return self._through_rest("feed_row", self.stages[0].feed_row(*rows))

    def feed_pixel(self, *values):
        return self._through_rest("feed_pixel", self.stages[0].feed_pixel(*values))

    def _through_rest(self, method: str, pending):
        """Pass the first stage's outputs through the other stages' ``method`` in order (a
        tuple output is several inputs of the next stage)."""
        for s in self.stages[1:]:
            feed = getattr(s, method)
            nxt = []
            for v in pending:
                nxt.extend(feed(*v) if isinstance(v, tuple) else feed(v))
            pending = nxt
        return pending


class RowStage(StreamBlock):
    """Base of a stage that needs a whole row before answering (latency one row).

    Subclasses implement :meth:`process_row` (all inputs' row ``y`` -> output row ``y``). In
    pixel mode the row is collected clock by clock and the output row leaves after the last
    pixel, as the ML-DP backtracking does in the ``N`` clocks after each scanline.
    """

    def _setup_rows(self, width, height, in_dtypes=(np.uint8,)):
        for name, v in (("width", width), ("height", height)):
            check_int(name, v, 1)
        self.width, self.height = int(width), int(height)
        self.n_inputs = len(in_dtypes)
        self.in_dtypes = tuple(np.dtype(d) for d in in_dtypes)
        self.latency_rows, self.latency_cols = 1, 0
        self._rowbuf = [np.zeros(self.width, dtype=d) for d in self.in_dtypes]
        self.reset()

    def reset(self) -> None:
        self._y = 0
        self._x = 0
        counter = self.__dict__.get("overflows")
        if counter is not None:  # overflow counts are per frame
            counter.reset()

    @property
    def buffer_bytes(self) -> int:
        return sum(b.nbytes for b in self._rowbuf)

    @abstractmethod
    def process_row(self, rows: tuple[np.ndarray, ...], y: int) -> np.ndarray:
        """Output row ``y`` from input row ``y`` of every input."""

    def feed_row(self, *rows):
        if len(rows) != self.n_inputs:
            raise InputError(f"{type(self).__name__} takes {self.n_inputs} row(s) per call; got {len(rows)}")
        if self._y >= self.height:
            raise InputError(f"frame already complete ({self.height} rows); call reset() first")
        for b, r in zip(self._rowbuf, rows, strict=True):
            b[:] = _check_row(r, self.width, b.dtype)
        y = self._y
        self._y += 1
        return [np.asarray(self.process_row(tuple(self._rowbuf), y))]

    def feed_pixel(self, *values):
        if len(values) != self.n_inputs:
            raise InputError(f"{type(self).__name__} takes {self.n_inputs} value(s) per clock; got {len(values)}")
        if self._y >= self.height:
            raise InputError(f"frame already complete ({self.height} rows); call reset() first")
        for b, v in zip(self._rowbuf, values, strict=True):
            b[self._x] = v
        self._x += 1
        if self._x < self.width:
            return []
        self._x = 0
        y = self._y
        self._y += 1
        return _items(self.process_row(tuple(self._rowbuf), y))


class Parallel(StreamBlock):
    """Identical-geometry stages side by side: input ``i`` feeds stage ``i``; outputs are
    tuples (one entry per stage), ready to feed a stage with as many inputs."""

    def __init__(self, stages: list[StreamBlock]):
        if not stages:
            raise ConfigError("Parallel needs at least one stage")
        geo = {(s.width, s.height, s.out_width, s.out_height, s.latency_rows, s.latency_cols) for s in stages}
        if len(geo) != 1:
            raise ConfigError("parallel stages must share frame size and latency")
        self.stages = list(stages)
        self.n_inputs = sum(s.n_inputs for s in stages)
        self.n_outputs = len(stages)
        s0 = stages[0]
        self.width, self.height = s0.width, s0.height
        self.latency_rows, self.latency_cols = s0.latency_rows, s0.latency_cols
        self.out_dtype = s0.out_dtype

    @property
    def out_width(self) -> int:
        return self.stages[0].out_width

    @property
    def out_height(self) -> int:
        return self.stages[0].out_height

    @property
    def buffer_bytes(self) -> int:
        return sum(s.buffer_bytes for s in self.stages)

    def reset(self) -> None:
        for s in self.stages:
            s.reset()

    def _split(self, args):
        out, k = [], 0
        for s in self.stages:
            out.append(args[k : k + s.n_inputs])
            k += s.n_inputs
        return out

    def feed_row(self, *rows):
        if len(rows) != self.n_inputs:
            raise InputError(f"Parallel takes {self.n_inputs} row(s) per call; got {len(rows)}")
        outs = [s.feed_row(*a) for s, a in zip(self.stages, self._split(rows), strict=True)]
        return list(zip(*outs, strict=True))

    def feed_pixel(self, *values):
        if len(values) != self.n_inputs:
            raise InputError(f"Parallel takes {self.n_inputs} value(s) per clock; got {len(values)}")
        outs = [s.feed_pixel(*a) for s, a in zip(self.stages, self._split(values), strict=True)]
        return list(zip(*outs, strict=True))


# ------------------------------------------------------------------------------------------
# disparity ranges of the matcher blocks (shared with the resource estimators, so kept numba-free)

def check_disparity_fields(cfg) -> None:
    """Validate ``min_disparity`` and ``max_disparity`` of a D-PE block config (hardware disparities
    are unsigned: ``0 <= min_disparity < max_disparity``).

    Parameters
    ----------
    cfg : frozen dataclass
        A block config with ``min_disparity`` and ``max_disparity`` fields; they are normalised to
        ``int`` in place.

    Raises
    ------
    ConfigError
        A field that is not an integer, a negative ``min_disparity`` or an empty range.
    """
    lo = check_int("min_disparity", cfg.min_disparity, 0)
    hi = check_int("max_disparity", cfg.max_disparity, lo + 1)
    object.__setattr__(cfg, "min_disparity", lo)
    object.__setattr__(cfg, "max_disparity", hi)


def check_disparity_range(width: int, min_disparity: int, max_disparity: int) -> None:
    """Reject a disparity range that reaches the image width.

    Parameters
    ----------
    width : int
        Image width, pixels.
    min_disparity, max_disparity : int
        The searched range ``[min_disparity, max_disparity)``.

    Raises
    ------
    ConfigError
        ``D = max_disparity - min_disparity >= width``, or a largest disparity
        ``max_disparity - 1`` with no right pixel anywhere in the row.
    """
    D = max_disparity - min_disparity
    if D >= width:
        raise ConfigError(
            f"num_disparities D={D} must be < the image width {width}; got D >= width"
        )
    if max_disparity - 1 >= width:
        raise ConfigError(
            f"the largest disparity {max_disparity - 1} must be < the image width {width} (no right pixel "
            f"exists for it anywhere in the row); got D >= width once min_disparity is added"
        )
