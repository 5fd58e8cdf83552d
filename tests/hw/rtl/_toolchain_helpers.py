"""A tiny private component with the RTL contract's ports, to test the toolchain on its own.

``LineXor(width, height)``: output pixel = input pixel XOR the pixel one row above (0 on row 0),
one row of block RAM (synchronous read), two clocks of latency, back-pressure honoured.
"""

from __future__ import annotations

import numpy as np
from amaranth import Module, Mux, Signal
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import In, Out


class LineXor(wiring.Component):
    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.latency_clocks = 2
        super().__init__({"i_valid": In(1), "i_ready": Out(1), "i_image": In(8),
                          "o_valid": Out(1), "o_ready": In(1), "o_data": Out(8)})

    def elaborate(self, platform):
        m = Module()
        W = self.width
        m.submodules.row = mem = memory.Memory(shape=8, depth=W, init=[])
        wr, rd = mem.write_port(), mem.read_port()
        x, y = Signal(range(W)), Signal(range(self.height))
        p1, v1, top1, adv, fire = Signal(8), Signal(), Signal(), Signal(), Signal()
        m.d.comb += [adv.eq(~self.o_valid | self.o_ready), self.i_ready.eq(adv), fire.eq(self.i_valid & adv),
                     rd.addr.eq(x), rd.en.eq(adv), wr.addr.eq(x), wr.data.eq(self.i_image), wr.en.eq(fire)]
        with m.If(adv):
            m.d.sync += [self.o_valid.eq(v1), self.o_data.eq(p1 ^ Mux(top1, 0, rd.data)),
                         v1.eq(fire), p1.eq(self.i_image), top1.eq(y == 0)]
        with m.If(fire):
            with m.If(x == W - 1):
                m.d.sync += [x.eq(0), y.eq(Mux(y == self.height - 1, 0, y + 1))]
            with m.Else():
                m.d.sync += x.eq(x + 1)
        return m


def line_xor_reference(img: np.ndarray) -> np.ndarray:
    """What :class:`LineXor` computes, in numpy."""
    up = np.zeros_like(img)
    up[1:] = img[:-1]
    return img ^ up


def write_line_xor_vectors(out_dir, img: np.ndarray, expected: np.ndarray | None = None) -> dict:
    """A vector folder for :class:`LineXor` in the layout of :func:`stereoslam.hw.vectors.write_vectors`."""
    from stereoslam.hw.vectors import MANIFEST, write_memh
    from stereoslam.io.jsonfile import write_json

    H, W = img.shape
    exp = line_xor_reference(img) if expected is None else expected
    out_dir.mkdir(parents=True, exist_ok=True)
    write_memh(out_dir / "in_image.hex", img.ravel(), 8)
    write_memh(out_dir / "out.hex", exp.ravel(), 8)
    m = {"block": "linexor", "config": {}, "width": W, "height": H,
         "inputs": [{"name": "image", "file": "in_image.hex", "bits": 8, "words": W * H}],
         "output": {"file": "out.hex", "bits": 8, "words": W * H, "encoding": "pixel ^ pixel above"},
         "latency": {"rows": 0, "cols": 0, "clocks": 2}}
    write_json(out_dir / MANIFEST, m)
    return m
