import numpy as np

from stereoslam.landmarks import _kernels as K
from stereoslam.landmarks.detect import DetectorConfig, scan_candidates
from stereoslam.landmarks.pattern import LandmarkSpec, render_landmark


def ref_scan_row(row, t_min, w, k, min_contrast, max_gap, min_tests):
    """Plain-Python transcription of the scanline test (module docstring of landmarks.detect)."""
    row = [int(v) for v in row]
    n = len(row)

    def side(c, t, d):
        s = (181 * t + 64) >> 7
        a, b, e = row[c + d * t], row[c + d * s], row[c + d * 2 * t]
        return abs(a - b) >= min_contrast and 2 * abs(a - e) < abs(a - b)

    def score(c):
        best = (0, 0, 0)
        cur, lo, gap = 0, 0, 0
        t = t_min
        while t <= w and c - 2 * t >= 0 and c + 2 * t < n:
            if side(c, t, 1) and side(c, t, -1):
                if cur == 0:
                    lo = t
                cur, gap = cur + 1, 0
                if cur > best[0]:
                    best = (cur, lo, t)
            elif cur > 0:
                gap += 1
                if gap > max_gap:
                    cur, gap = 0, 0
            t += k
        return best

    out, run = [], None
    for c in range(2 * t_min, n - 2 * t_min):
        sc, lo, hi = score(c)
        if sc >= min_tests:
            run = [c, sc, lo, hi] if run is None else [run[0], max(run[1], sc), min(run[2], lo), max(run[3], hi)]
        elif run is not None:
            out.append(((run[0] + c - 1) // 2, run[2], run[3], run[1]))
            run = None
    if run is not None:
        out.append(((run[0] + n - 2 * t_min - 1) // 2, run[2], run[3], run[1]))
    return out


def test_scan_equals_reference():
    card = render_landmark(9, LandmarkSpec(), px_per_m=400)
    rng = np.random.default_rng(4)
    rows = [card[20], card[40], rng.integers(0, 256, 300).astype(np.uint8),
            np.repeat(rng.integers(0, 256, 40), 7).astype(np.uint8)]
    cfg = DetectorConfig()
    for row in rows:
        row = np.ascontiguousarray(row)
        bufs = [np.zeros(64, np.int64) for _ in range(4)]
        m = K.scan_row(row, cfg.t_min, cfg.w, cfg.k, cfg.min_contrast, cfg.max_gap, cfg.min_tests, *bufs)
        got = [(int(bufs[0][i]), int(bufs[1][i]), int(bufs[2][i]), int(bufs[3][i])) for i in range(m)]
        assert got == ref_scan_row(row, cfg.t_min, cfg.w, cfg.k, cfg.min_contrast, cfg.max_gap, cfg.min_tests)
    # the card's pattern rows are found at its centre column
    img = np.ascontiguousarray(card[10:70])
    cands = scan_candidates(img)
    centre = card.shape[1] // 2
    assert len(cands) >= 50 and np.all(np.abs(np.median(cands[:, 1]) - centre) <= 1)


def _runs_centres(mask_row: np.ndarray) -> list[int]:
    """Floor midpoints of the runs of consecutive True columns of a row."""
    d = np.diff(np.concatenate([[0], mask_row.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return [int(c) for c in (starts + ends) // 2]


def test_scan_kernel_equals_bench_numpy_peer():
    """``stereoslam bench landmarks`` times the kernel against a plain-numpy peer: both accept the
    same centres on every row (the peer's mask, cut into runs, gives the kernel's run midpoints)."""
    from stereoslam.bench.peers import numpy_scan
    from stereoslam.sim.landmark_scene import detection_scene

    img = np.ascontiguousarray(detection_scene(2.0, 15.0, 1.0, landmark_id=5, seed=1).image[::6])
    cfg = DetectorConfig()
    mask = numpy_scan(img, cfg.t_min, cfg.w, cfg.k, cfg.min_contrast, cfg.max_gap, cfg.min_tests)
    assert mask.shape == img.shape and mask.any()
    bufs = [np.zeros(img.shape[1], np.int64) for _ in range(4)]
    for y in range(img.shape[0]):
        m = K.scan_row(img[y], cfg.t_min, cfg.w, cfg.k, cfg.min_contrast, cfg.max_gap, cfg.min_tests, *bufs)
        assert [int(c) for c in bufs[0][:m]] == _runs_centres(mask[y]), y
