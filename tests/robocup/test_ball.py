import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup.ball import BallFinderConfig, BallFinderStream, find_ball

BIG = 1 << 30


def ref_ball(cls, ball, noise=50, min_w=3, min_h=3):
    """Plain-Python transcription of section 3.5 (module docstring of stereoslam.robocup.ball)."""
    mnx, mxx, mny, mxy = BIG, -1, BIG, -1
    prev = False
    found = (BIG, -1, BIG, -1, 0)
    for y in range(cls.shape[0]):
        red = False
        for x in range(1, cls.shape[1]):
            if cls[y, x] == ball and cls[y, x - 1] == ball:
                if mnx > mxx:
                    mnx, mxx, red = x - 1, x, True
                elif x - 1 < mnx - noise or x > mxx + noise:
                    continue
                else:
                    mnx, mxx, red = min(mnx, x - 1), max(mxx, x), True
        if red:
            mxy = y
            if not prev:
                mny = y
            w, h = mxx - mnx + 1, mxy - mny + 1
            if w >= min_w and h >= min_h and w * h > found[4]:
                found = (mnx, mxx, mny, mxy, w * h)
        elif prev:
            mnx, mxx, mny, mxy = BIG, -1, BIG, -1
        prev = red
    return found[:4]


def _disc(img, cx, cy, r, val):
    yy, xx = np.mgrid[: img.shape[0], : img.shape[1]]
    img[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = val


def test_equals_reference_on_random_scenes():
    rng = np.random.default_rng(5)
    for _ in range(30):
        cls = np.full((60, 120), 5, np.uint8)
        for _ in range(rng.integers(0, 3)):
            _disc(cls, rng.integers(0, 120), rng.integers(0, 60), rng.integers(2, 15), 4)
        noise = rng.random(cls.shape) < 0.03
        cls[noise] = 4
        det = find_ball(cls, 4)
        assert (det.min_x, det.max_x, det.min_y, det.max_y) == ref_ball(cls, 4)


def test_disc_box_and_noise_rejection():
    cls = np.full((100, 200), 5, np.uint8)
    _disc(cls, 60, 40, 12, 4)
    cls[45, 150:152] = 4  # two consecutive red points 78 px to the right: noise
    det = find_ball(cls, 4)
    # rows 28 and 52 hold a single disc pixel (no two consecutive red points)
    assert (det.min_x, det.max_x, det.min_y, det.max_y) == (48, 72, 29, 51)
    assert det.centre == (60.0, 40.0)
    # a single red pixel is never a red point
    cls2 = np.full((10, 10), 5, np.uint8)
    cls2[5, 5] = 4
    none = find_ball(cls2, 4)
    assert not none.found and none.min_x > none.max_x and none.min_y > none.max_y


def test_stream_equals_frame():
    cls = np.full((50, 80), 5, np.uint8)
    _disc(cls, 30, 25, 9, 4)
    s = BallFinderStream(4)
    for row in cls:
        s.push_row(row)
    assert s.result() == find_ball(cls, 4)


def test_bad_inputs():
    with pytest.raises(ConfigError):
        BallFinderConfig(min_width=1)
    with pytest.raises(InputError):
        find_ball(np.zeros((4, 4, 3), np.uint8), 4)
