import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup.lines import LinealyzerConfig, LinealyzerStream, find_lines

WHITE, GREEN = 1, 5


class RefLinealyzer:
    """Plain-Python transcription of section 3.6 (module docstring of stereoslam.robocup.lines)."""

    def __init__(self, c: LinealyzerConfig):
        self.c = c
        self.mem = [None] * c.max_lines

    def segments(self, row):
        out, x, w = [], 1, len(row)
        while x < w:
            if row[x] == WHITE and row[x - 1] == GREEN:
                s = x
                while x < w and row[x] == WHITE:
                    x += 1
                if x < w and row[x] == GREEN and self.c.min_width <= x - s <= self.c.max_width:
                    out.append(((s + x - 1) // 2, x - s))
            else:
                x += 1
        return out

    def tail(self, ln):
        b, m = self.c.block, ln["n"] % self.c.block
        if ln["valid"] and not ln["frozen"] and not ln["tail"] and m > 1:
            if abs((ln["c"] - ln["bs"]) * (b - 1) - ln["s1"] * (m - 1)) <= self.c.slope_margin * (b - 1):
                ln["end"] = (ln["c"], ln["last"])
        ln["tail"] = True

    def row(self, y, row):
        c = self.c
        for centre, _width in self.segments(row):
            hit = None
            for ln in self.mem:
                if ln is not None and ln["last"] == y - 1 and abs(centre - ln["c"]) <= c.centre_tol:
                    hit = ln
                    break
            if hit is None:
                for i, ln in enumerate(self.mem):
                    if ln is None:
                        self.mem[i] = {"row0": y, "x0": centre, "n": 1, "c": centre, "last": y, "bs": centre, "s1": 0,
                                       "valid": False, "frozen": False, "end": (centre, y), "tail": False}
                        break
                continue
            hit["c"], hit["last"], hit["n"] = centre, y, hit["n"] + 1
            n = hit["n"]
            if (n - 1) % c.block == 0:
                hit["bs"] = centre
            if n % c.block == 0:
                s = centre - hit["bs"]
                if n // c.block == 1:
                    hit["s1"] = s
                elif not hit["frozen"]:
                    if abs(s - hit["s1"]) <= c.slope_margin:
                        if n >= c.valid_rows:
                            hit["valid"] = True
                        if hit["valid"]:
                            hit["end"] = (centre, y)
                    else:
                        hit["frozen"] = True
        for i, ln in enumerate(self.mem):
            if ln is None:
                continue
            if c.tail_update and ln["last"] == y - 1:
                self.tail(ln)
            if not ln["valid"] and ln["row0"] + ln["n"] < y:
                self.mem[i] = None

    def run(self, cls):
        for y in range(cls.shape[0]):
            self.row(y, cls[y])
        for ln in self.mem:
            if ln is not None and self.c.tail_update and not ln["tail"]:
                self.tail(ln)
        return [((ln["x0"], ln["row0"]), ln["end"]) for ln in self.mem if ln is not None and ln["valid"]]


def draw_lines(rng, h=120, w=160, n=4, noise=0.01):
    cls = np.full((h, w), GREEN, np.uint8)
    truth = []
    for _ in range(n):
        x0, y0 = rng.uniform(10, w - 10), rng.uniform(0, h / 2)
        slope = rng.uniform(-1.5, 1.5)
        y1 = rng.uniform(y0 + 10, h)
        half = rng.uniform(1, 4)
        for y in range(int(np.ceil(y0)), int(y1)):
            xc = x0 + slope * (y - y0)
            a, b = int(round(xc - half)), int(round(xc + half))
            cls[y, max(0, a):max(0, min(w, b + 1))] = WHITE
        truth.append(((x0, y0), (x0 + slope * (y1 - y0), y1)))
    flip = rng.random(cls.shape) < noise
    cls[flip] = rng.integers(0, 8, int(flip.sum()))
    return cls, truth


@pytest.mark.parametrize("tail", [True, False])
def test_equals_reference(tail):
    rng = np.random.default_rng(11)
    cfg = LinealyzerConfig(tail_update=tail, max_lines=8)
    n_valid = 0
    for _ in range(25):
        cls, _ = draw_lines(rng)
        got = find_lines(cls, WHITE, GREEN, cfg)
        ref = RefLinealyzer(cfg).run(cls)
        assert [(tuple(s), tuple(e)) for s, e in zip(got.start_uv.tolist(), got.end_uv.tolist(), strict=True)] == ref
        n_valid += len(ref)
    assert n_valid > 20  # the scenes exercise valid lines, not only rejections


def test_single_line_endpoints():
    cls = np.full((100, 80), GREEN, np.uint8)
    for y in range(10, 70):
        xc = 20 + 0.5 * (y - 10)
        cls[y, int(xc) - 2:int(xc) + 3] = WHITE
    lines = find_lines(cls, WHITE, GREEN)
    assert len(lines) == 1
    assert lines.start_uv[0].tolist() == [20, 10]
    assert lines.end_uv[0].tolist() == [49, 69]  # tail update reaches the last row
    paper = find_lines(cls, WHITE, GREEN, LinealyzerConfig(tail_update=False))
    assert paper.end_uv[0].tolist() == [47, 65]  # last complete 8-row block (rows 58..65)
    short = cls.copy()
    short[25:] = GREEN  # 15 rows: never valid
    assert len(find_lines(short, WHITE, GREEN)) == 0


def test_stream_equals_frame():
    rng = np.random.default_rng(2)
    cls, _ = draw_lines(rng)
    s = LinealyzerStream(cls.shape[1], WHITE, GREEN)
    for row in cls:
        s.push_row(row)
    a, b = s.end_frame(), find_lines(cls, WHITE, GREEN)
    assert np.array_equal(a.start_uv, b.start_uv) and np.array_equal(a.end_uv, b.end_uv)


def test_bad_inputs():
    with pytest.raises(ConfigError, match="valid_rows"):
        LinealyzerConfig(valid_rows=12)
    with pytest.raises(ConfigError):
        LinealyzerConfig(min_width=5, max_width=2)
    with pytest.raises(InputError):
        find_lines(np.zeros((3, 3), np.float64), WHITE, GREEN)
