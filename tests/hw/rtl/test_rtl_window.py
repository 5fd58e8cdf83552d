"""The shared RTL window generator and simulator: every window tap, in every border mode, equals
the golden border logic of :mod:`stereoslam.hw.stream`, under input bubbles and output stalls."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("amaranth")

from amaranth.hdl import Cat, Module  # noqa: E402
from amaranth.lib import wiring  # noqa: E402
from amaranth.lib.wiring import In, Out  # noqa: E402

from stereoslam.errors import ConfigError, InputError  # noqa: E402
from stereoslam.hw.rtl import require_amaranth  # noqa: E402
from stereoslam.hw.rtl._window import (  # noqa: E402
    Pipe,
    SkidOutput,
    WindowGenerator,
    border_offsets,
)
from stereoslam.hw.rtl.simulate import simulate  # noqa: E402
from stereoslam.hw.stream import BORDER_MODES, border_index  # noqa: E402


class WindowProbe(wiring.Component):
    """Outputs every pixel of the window, packed (tap (r, c) at bits 8*(r*ww + c))."""

    def __init__(self, width, height, win_h, win_w, border, cval=0, _fault=None):
        self.width, self.height = width, height
        self.win_h, self.win_w, self.border, self.cval, self._fault = win_h, win_w, border, cval, _fault
        super().__init__({"i_valid": In(1), "i_ready": Out(1), "i_image": In(8),
                          "o_valid": Out(1), "o_ready": In(1), "o_data": Out(8 * win_h * win_w)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.wg = wg = WindowGenerator(self.width, self.height, self.win_h, self.win_w, self.border,
                                               self.cval, (8,), _fault=self._fault)
        m.submodules.out = out = SkidOutput(8 * self.win_h * self.win_w)
        pipe = Pipe(m, out.en)
        packed = pipe.reg(Cat(*[v for row in wg.o_window[0] for v in row]))
        m.d.comb += [
            wg.en.eq(out.en), wg.i_valid.eq(self.i_valid), self.i_ready.eq(wg.i_ready),
            wg.i_data[0].eq(self.i_image),
            out.p_valid.eq(pipe.delay(wg.o_valid, 1)), out.p_data.eq(packed),
            self.o_valid.eq(out.o_valid), self.o_data.eq(out.o_data), out.o_ready.eq(self.o_ready),
        ]
        return m


def reference_windows(img, win_h, win_w, border, cval=0):
    H, W = img.shape
    ry, rx = win_h // 2, win_w // 2
    words = []
    for y in range(H):
        for x in range(W):
            w = 0
            for r in range(win_h):
                for c in range(win_w):
                    yy = border_index(y + r - ry, H, border)
                    xx = border_index(x + c - rx, W, border)
                    v = cval if (yy < 0 or xx < 0) else int(img[yy, xx])
                    w |= v << (8 * (r * win_w + c))
            words.append(w)
    return words


@pytest.mark.parametrize("border", BORDER_MODES)
def test_window_taps_equal_golden_border_logic(border):
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (7, 9), dtype=np.uint8)
    probe = WindowProbe(9, 7, 5, 3, border, cval=17)
    res = simulate(probe, {"image": np.stack([img, img[::-1].copy()])}, o_ready_pattern=0.6,
                   i_valid_pattern=0.8, seed=1)
    want = reference_windows(img, 5, 3, border, 17) + reference_windows(img[::-1], 5, 3, border, 17)
    assert [int(w) for w in res.words] == want


def test_window_3x5_odd_width_and_cycles_per_frame():
    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (6, 11), dtype=np.uint8)
    probe = WindowProbe(11, 6, 3, 5, "reflect101")
    res = simulate(probe, {"image": img}, frames=2)
    assert [int(w) for w in res.words] == reference_windows(img, 3, 5, "reflect101") * 2
    # steady state: W*(H+ry)+rx clocks per frame, no stalls
    assert res.steady_cycles_per_frame == 11 * (6 + 1) + 2
    # first word: after ry rows + rx columns, plus 2 window stages, 1 datapath register, 1 output register
    assert res.first_output_cycle == 11 * 1 + 2 + 4


def test_short_linebuffer_fault_differs():
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (6, 8), dtype=np.uint8)
    res = simulate(WindowProbe(8, 6, 3, 3, "replicate", _fault="short_linebuffer"), {"image": img})
    assert [int(w) for w in res.words] != reference_windows(img, 3, 3, "replicate")


def test_border_offsets_and_rejections():
    assert border_offsets(0, 5, 1, "reflect101") == [1, 0, 1]
    assert border_offsets(4, 5, 1, "replicate") == [-1, 0, 0]
    assert border_offsets(0, 5, 1, "constant") == [None, 0, 1]
    with pytest.raises(ConfigError, match="larger than the image"):
        WindowGenerator(4, 4, 5, 3)
    with pytest.raises(ConfigError, match="border must be one of"):
        WindowGenerator(8, 8, 3, 3, "wrap")
    with pytest.raises(InputError, match="no input port i_left"):
        simulate(WindowProbe(8, 6, 3, 3, "constant"), {"left": np.zeros((6, 8), np.uint8)})
    assert require_amaranth().__name__ == "amaranth"


def test_missing_amaranth_gives_one_line(monkeypatch):
    import importlib
    import sys

    for mod in [m for m in sys.modules if m == "amaranth" or m.startswith("amaranth.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "amaranth", None)  # import amaranth -> ImportError
    for mod in ("stereoslam.hw.rtl._window", "stereoslam.hw.rtl.sad"):
        monkeypatch.delitem(sys.modules, mod, raising=False)
    with pytest.raises(ConfigError, match=r"needs the 'hw' extra: pip install 'stereoslam\[hw\]'"):
        importlib.import_module("stereoslam.hw.rtl.sad")
    with pytest.raises(ConfigError, match="simulate needs the 'hw' extra"):
        simulate(object(), {})
