import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup.majority import MajorityConfig, majority_filter


def ref_majority(cls, n):
    h, w = cls.shape
    r = n // 2
    out = np.empty_like(cls)
    for y in range(h):
        for x in range(w):
            win = cls[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1].ravel()
            counts = np.bincount(win, minlength=16)
            best = counts.max()
            c0 = cls[y, x]
            out[y, x] = c0 if counts[c0] == best else int(np.flatnonzero(counts == best)[0])
    return out


@pytest.mark.parametrize("n", [1, 3, 5])
def test_majority_equals_reference(n):
    rng = np.random.default_rng(n)
    cls = rng.integers(0, 4, (31, 37), dtype=np.uint8)
    cls[5:20, 5:25] = 7
    assert np.array_equal(majority_filter(cls, MajorityConfig(n)), ref_majority(cls, n))


def test_majority_removes_salt_noise():
    cls = np.full((20, 20), 5, np.uint8)
    cls[4, 4] = 1
    cls[10, 10:12] = 3
    out = majority_filter(cls)
    assert np.all(out == 5)


def test_bad_inputs():
    with pytest.raises(ConfigError, match="odd"):
        MajorityConfig(4)
    with pytest.raises(InputError, match="4-bit"):
        majority_filter(np.full((3, 3), 16, np.uint8))
    with pytest.raises(InputError, match="uint8"):
        majority_filter(np.zeros((3, 3), np.int32))
