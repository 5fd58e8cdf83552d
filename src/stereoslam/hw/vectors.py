"""HDL test vectors: ``$readmemh`` hex files, a JSON manifest and a clock-by-clock golden model.

:func:`write_vectors` streams the input frame(s) through a block and writes, in a folder,

* one ``in_<name>.hex`` per input stream and ``out.hex`` for the expected output: one word per
  line, lower-case hex, zero-padded to ``ceil(bits / 4)`` digits, no address markers, raster
  order (row by row, left to right), one input word per clock without blanking; output words
  in the order the block emits them (also raster order);
* ``manifest.json``: block name and configuration, frame size, word widths, output encoding,
  latency (rows, columns, clocks) and the stream order. The configuration holds the block
  config's fields under their own names; for the stereo blocks the searched range is
  ``min_disparity`` and ``max_disparity`` with ``max_disparity`` exclusive, as
  :func:`stereoslam.stereo.compute_disparity` and ``stereoslam disparity --max-disparity``.

:func:`read_memh` is a small ``$readmemh``-style parser (``//`` and ``/* */`` comments,
``@address`` markers, whitespace-separated words; ``x``/``z`` digits rejected).
:class:`GoldenModel` is the plain-Python reference a cocotb testbench calls once per clock:
``model.clock(left_word, right_word)`` returns the output words that leave the block on that
clock (usually zero or one; at the end of a row or frame the flushed border outputs).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np

from stereoslam._validate import check_output_dir, writing
from stereoslam.errors import DatasetError, InputError
from stereoslam.hw.registry import get_spec, make_block
from stereoslam.io.jsonfile import write_json

MANIFEST = "manifest.json"


def hex_digits(bits: int) -> int:
    """Hex digits per word for a ``bits``-wide word.

    Parameters
    ----------
    bits : int
        Word width, >= 1.

    Returns
    -------
    int
        ``ceil(bits / 4)``, the characters of one word in a ``$readmemh`` file.

    Raises
    ------
    InputError
        ``bits < 1``.

    Examples
    --------
    >>> hex_digits(12)   # a 12-bit 3x3 SAD cost
    3
    """
    if bits < 1:
        raise InputError(f"word width must be >= 1 bit; got {bits}")
    return math.ceil(bits / 4)


def write_memh(path, words, bits: int, header: str | None = None) -> Path:
    """Write unsigned ``words`` as a ``$readmemh`` file, one ``bits``-wide word per line.

    Parameters
    ----------
    path : str or Path
        File to write.
    words : array_like of int
        Non-negative words, written in order.
    bits : int
        Word width.
    header : str, optional
        Written first as ``//`` comment lines.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        A negative word or one that does not fit in ``bits`` bits.
    """
    w = np.asarray(words).ravel()
    if w.size and (w.dtype.kind not in "ui" or (w.dtype.kind == "i" and w.min() < 0)):
        raise InputError(f"memh words must be non-negative integers; got dtype {w.dtype}")
    w = w.astype(np.uint64)
    if bits < 64 and w.size and int(w.max()) >= (1 << bits):
        raise InputError(f"a word {int(w.max()):#x} does not fit in {bits} bits")
    nd = hex_digits(bits)
    path = Path(path)
    with writing(path), path.open("w") as fh:
        if header:
            for line in header.splitlines():
                fh.write(f"// {line}\n")
        fh.write("\n".join(format(int(v), f"0{nd}x") for v in w))
        if w.size:
            fh.write("\n")
    return path


_TOKEN = re.compile(r"@?[0-9a-fA-F_xXzZ]+")


def read_memh(path, depth: int | None = None) -> np.ndarray:
    """Read a ``$readmemh`` file into a uint64 array (address order).

    Parameters
    ----------
    path : str or Path
    depth : int, optional
        Memory depth; unwritten addresses below it are 0. Default: up to the last written one.

    Returns
    -------
    (depth,) uint64

    Raises
    ------
    DatasetError
        A token that is not a hex word, or ``x``/``z`` digits.
    """
    text = Path(path).read_text()
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    mem: dict[int, int] = {}
    addr = 0
    for tok in text.split():
        if not _TOKEN.fullmatch(tok):
            raise DatasetError(f"{path}: not a hex word: {tok!r}")
        if tok.startswith("@"):
            addr = int(tok[1:].replace("_", ""), 16)
            continue
        t = tok.replace("_", "")
        if re.search(r"[xXzZ]", t):
            raise DatasetError(f"{path}: unknown (x/z) digits are not supported: {tok!r}")
        mem[addr] = int(t, 16)
        addr += 1
    n = depth if depth is not None else (max(mem) + 1 if mem else 0)
    out = np.zeros(n, np.uint64)
    for a, v in mem.items():
        if a < n:
            out[a] = v
    return out


def _config_dict(config) -> dict:
    d = asdict(config)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def _input_words(frame: np.ndarray, bits: int) -> np.ndarray:
    f = np.asarray(frame)
    if f.ndim == 3 and f.shape[2] == 3 and bits == 24:
        from stereoslam.hw.colour import pack_rgb

        return pack_rgb(f)
    return f


def write_vectors(block: str, frames: list[np.ndarray], out_dir, **params) -> dict:
    """Stream ``frames`` through ``block`` and write its test vectors to ``out_dir``.

    Parameters
    ----------
    block : str
        Block name (see :func:`stereoslam.hw.registry.block_names`).
    frames : list of ndarray
        One frame per input stream: ``(H, W)`` uint8 grey, or ``(H, W, 3)`` uint8 RGB for the
        colour block (streamed as packed ``R << 16 | G << 8 | B`` words).
    out_dir : str or Path
        Output folder, created if needed; checked before the block runs.
    **params
        Block configuration.

    Returns
    -------
    dict
        The manifest that was written.

    Raises
    ------
    InputError
        Wrong number or dtype of frames, or an ``out_dir`` that cannot be written (a file, under
        a file, no permission).
    """
    out_dir = check_output_dir(out_dir, "out_dir")
    spec = get_spec(block)
    if len(frames) != len(spec.inputs):
        raise InputError(f"block {block!r} takes {len(spec.inputs)} input image(s) "
                         f"({', '.join(n for n, _ in spec.inputs)}); got {len(frames)}")
    frames = [np.ascontiguousarray(f) for f in frames]
    for f in frames:
        if f.dtype != np.uint8:
            raise InputError(f"input images must be uint8; got {f.dtype}")
    H, W = frames[0].shape[:2]
    blk, config = make_block(block, W, H, **params)
    words_in = [_input_words(f, bits) for (_, bits), f in zip(spec.inputs, frames, strict=True)]
    out = blk.run(*(w if bits == 24 else f for (_, bits), w, f in zip(spec.inputs, words_in, frames, strict=True)))
    out_bits = spec.out_bits(config)
    words = spec.encode(out, config)
    with writing(out_dir, folder=True):
        out_dir.mkdir(parents=True, exist_ok=True)
    inputs = []
    for (name, bits), w in zip(spec.inputs, words_in, strict=True):
        fn = f"in_{name}.hex"
        write_memh(out_dir / fn, w, bits, header=f"{block} input {name}: {W}x{H}, {bits} bits")
        inputs.append({"name": name, "file": fn, "bits": bits, "words": W * H})
    write_memh(out_dir / "out.hex", words, out_bits, header=f"{block} expected output: {spec.encoding}")
    manifest = {
        "block": block,
        "config": _config_dict(config),
        "width": W,
        "height": H,
        "inputs": inputs,
        "output": {"file": "out.hex", "bits": out_bits, "words": int(words.size), "encoding": spec.encoding},
        "latency": {"rows": blk.latency_rows, "cols": blk.latency_cols, "clocks": blk.latency_clocks},
        "order": "raster (row-major), one input word per clock, no blanking; outputs in emission order",
    }
    write_json(out_dir / MANIFEST, manifest)
    return manifest


def read_vectors(out_dir) -> tuple[dict, list[np.ndarray], np.ndarray]:
    """Read a vector folder written by :func:`write_vectors`.

    Parameters
    ----------
    out_dir : str or Path

    Returns
    -------
    manifest : dict
    inputs : list of (H, W) uint64
        Input words per stream.
    output : (H, W) uint64
        Expected output words.

    Raises
    ------
    DatasetError
        No manifest, or an output file whose length disagrees with it.
    """
    out_dir = Path(out_dir)
    mpath = out_dir / MANIFEST
    if not mpath.is_file():
        raise DatasetError(f"no {MANIFEST} in {out_dir}")
    m = json.loads(mpath.read_text())
    H, W = m["height"], m["width"]
    ins = [read_memh(out_dir / i["file"]).reshape(H, W) for i in m["inputs"]]
    out = read_memh(out_dir / m["output"]["file"])
    if out.size != m["output"]["words"]:
        raise DatasetError(f"{m['output']['file']} has {out.size} words; manifest says {m['output']['words']}")
    return m, ins, out.reshape(H, W)


class GoldenModel:
    """Clock-by-clock reference model of a block, for cocotb testbenches.

    Parameters
    ----------
    block : str
    width, height : int
    **params
        Block configuration.

    Examples
    --------
    In a cocotb test::

        model = GoldenModel.from_manifest("vectors/")
        for clk in range(W * H):
            for word in model.clock(int(dut.left.value), int(dut.right.value)):
                expected.append(word)
    """

    def __init__(self, block: str, width: int, height: int, **params):
        self.spec = get_spec(block)
        self.block, self.config = make_block(block, width, height, **params)
        self.width, self.height = width, height
        self.out_bits = self.spec.out_bits(self.config)
        self.n_clocks = 0

    @classmethod
    def from_manifest(cls, out_dir) -> GoldenModel:
        m = json.loads((Path(out_dir) / MANIFEST).read_text())
        cfg = {k: (tuple(v) if isinstance(v, list) else v) for k, v in m["config"].items()}
        return cls(m["block"], m["width"], m["height"], **cfg)

    def reset(self) -> None:
        """Start of frame."""
        self.block.reset()
        self.n_clocks = 0

    def clock(self, *in_words: int) -> list[int]:
        """One clock: one word per input stream in; the output words leaving on this clock."""
        if len(in_words) != len(self.spec.inputs):
            raise InputError(f"{self.spec.name} takes {len(self.spec.inputs)} word(s) per clock; got {len(in_words)}")
        vals = []
        for (_, bits), w in zip(self.spec.inputs, in_words, strict=True):
            w = int(w)
            if not 0 <= w < (1 << bits):
                raise InputError(f"input word {w:#x} does not fit in {bits} bits")
            vals.append(w)
        self.n_clocks += 1
        out = self.block.feed_pixel(*vals)
        if not out:
            return []
        return [int(v) for v in self.spec.encode(np.asarray(out), self.config)]
