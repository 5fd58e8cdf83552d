import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup.transitions import TransitionStereoConfig, TransitionStereoStream, match_transitions


def ref_transitions(row):
    return [(x, int(row[x - 1]), int(row[x])) for x in range(1, len(row)) if row[x] != row[x - 1]]


def ref_match(cl, cr, cam=8, rng_px=150, partial=True):
    """Plain-Python transcription of section 3.7 (module docstring of stereoslam.robocup.transitions)."""
    out = []
    for y in range(cl.shape[0]):
        left, right = ref_transitions(cl[y]), ref_transitions(cr[y])
        head = 0
        for xr, f, t in right:
            if head >= len(left):
                break
            camv = list(range(head, min(len(left), head + cam)))
            good = next((a for a in camv if left[a][1:] == (f, t) and 0 <= left[a][0] - xr <= rng_px), None)
            if good is not None:
                out.append((y, left[good][0], xr, left[good][0] - xr, f, t, 0))
                head = good + 1
                continue
            if not partial:
                continue
            fa = next((a for a in camv if left[a][1] == f and 0 <= left[a][0] - xr <= rng_px), None)
            if fa is None:
                continue
            ta = next((a for a in camv if a > fa and left[a][2] == t and 0 <= left[a][0] - xr <= rng_px), None)
            if ta is None:
                continue
            for a, kind in ((fa, 1), (ta, 2)):
                out.append((y, left[a][0], xr, left[a][0] - xr, left[a][1], left[a][2], kind))
            head = ta + 1
    return out


def _as_tuples(m):
    return list(zip(m.row.tolist(), m.x_left.tolist(), m.x_right.tolist(), m.disparity.tolist(), m.cfrom.tolist(),
                    m.cto.tolist(), m.kind.tolist(), strict=True))


@pytest.mark.parametrize("cam,partial", [(8, True), (3, True), (8, False)])
def test_equals_reference(cam, partial):
    rng = np.random.default_rng(cam)
    h, w = 40, 300
    cl = np.repeat(rng.integers(0, 4, (h, w // 6)), 6, axis=1).astype(np.uint8)
    shift = rng.integers(0, 30, h)
    cr = np.stack([np.roll(cl[y], -shift[y]) for y in range(h)])
    flip = rng.random(cr.shape) < 0.02
    cr[flip] = rng.integers(0, 4, int(flip.sum()))
    cfg = TransitionStereoConfig(cam_size=cam, partial=partial)
    got = match_transitions(cl, cr, cfg)
    ref = ref_match(cl, cr, cam, 150, partial)
    assert _as_tuples(got) == ref
    assert len(ref) > 200


def test_partial_match_infers_transition():
    # left sees ball-grass-line, right sees ball-line (the ChipVision2 paper's example)
    BALL, GRASS, LINE = 4, 5, 1
    cl = np.full((1, 100), GRASS, np.uint8)
    cl[0, 20:40] = BALL
    cl[0, 43:50] = LINE
    cr = np.full((1, 100), GRASS, np.uint8)
    cr[0, 10:30] = BALL
    cr[0, 30:37] = LINE
    m = match_transitions(cl, cr)
    rows = _as_tuples(m)
    assert rows[0] == (0, 20, 10, 10, GRASS, BALL, 0)
    assert rows[1] == (0, 40, 30, 10, BALL, GRASS, 1)  # from-colour match
    assert rows[2] == (0, 43, 30, 13, GRASS, LINE, 2)  # to-colour match
    assert rows[3] == (0, 50, 37, 13, LINE, GRASS, 0)
    assert np.allclose(m.mean_x[:1], 15.0)


def test_stream_equals_frame():
    rng = np.random.default_rng(9)
    cl = np.repeat(rng.integers(0, 4, (12, 30)), 5, axis=1).astype(np.uint8)
    cr = np.roll(cl, -7, axis=1)
    st = TransitionStereoStream(cl.shape[1])
    for a, b in zip(cl, cr, strict=True):
        st.push_rows(a, b)
    assert _as_tuples(st.result()) == _as_tuples(match_transitions(cl, cr))
    assert np.all(st.result().disparity[st.result().kind == 0] == 7)


def test_range_limit():
    cl = np.zeros((1, 400), np.uint8)
    cl[0, 300:] = 5
    cr = np.zeros((1, 400), np.uint8)
    cr[0, 100:] = 5
    assert len(match_transitions(cl, cr)) == 0  # d = 200 > 150
    # max_disparity is exclusive (the project's [min, max) convention): 200 itself is out of range
    assert len(match_transitions(cl, cr, TransitionStereoConfig(max_disparity=200))) == 0
    assert len(match_transitions(cl, cr, TransitionStereoConfig(max_disparity=201))) == 1
    assert len(match_transitions(cl, cr, TransitionStereoConfig(min_disparity=201, max_disparity=300))) == 0


def test_default_range_is_the_papers_150_px_inclusive():
    """The default [0, 151) keeps the earlier inclusive 0..150: d = 150 matches, d = 151 does not."""
    assert TransitionStereoConfig().min_disparity == 0 and TransitionStereoConfig().max_disparity == 151
    assert TransitionStereoConfig().num_disparities == 151
    for d, n in ((150, 1), (151, 0)):
        cl = np.zeros((1, 400), np.uint8)
        cl[0, 100 + d:] = 5
        cr = np.zeros((1, 400), np.uint8)
        cr[0, 100:] = 5
        m = match_transitions(cl, cr)
        assert len(m) == n
        assert m.disparity.tolist() == [d] * n
        st = TransitionStereoStream(400)
        st.push_rows(cl[0], cr[0])
        assert len(st.result()) == n


def test_bad_inputs():
    with pytest.raises(InputError, match="same shape"):
        match_transitions(np.zeros((2, 5), np.uint8), np.zeros((2, 6), np.uint8))
    with pytest.raises(ConfigError):
        TransitionStereoConfig(cam_size=0)
    with pytest.raises(ConfigError, match="max_disparity"):
        TransitionStereoConfig(min_disparity=10, max_disparity=10)  # an empty range
    with pytest.raises(ConfigError, match="min_disparity"):
        TransitionStereoConfig(min_disparity=-1)
