import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.landmarks.pattern import (
    LandmarkSpec,
    crc3,
    decode_bits,
    encode_bits,
    landmark_svg,
    reflectance,
    render_landmark,
    stripe_profile,
)


def test_bar_code_round_trip_and_single_errors():
    spec = LandmarkSpec()
    for i in range(spec.max_id + 1):
        cells = encode_bits(i, spec)
        assert cells.shape == (spec.n_cells,) and cells[0] == 1 and cells[-1] == 1
        assert decode_bits(cells, spec) == i
        for k in range(1, spec.n_cells - 1):  # CRC-3 catches every single-bit error
            bad = cells.copy()
            bad[k] ^= 1
            assert decode_bits(bad, spec) is None
    assert crc3(0, 6) == 0 and crc3(0b100000, 6) != 0
    assert decode_bits([0] + [1] * (spec.n_cells - 1), spec) is None


def test_profile_is_self_similar():
    spec = LandmarkSpec()
    R = spec.half_width
    rng = np.random.default_rng(0)
    x = R * 2.0 ** -rng.uniform(1.0, spec.octaves - 0.5, 2000) * rng.choice([-1, 1], 2000)
    phase = (2 * np.log2(R / np.abs(x))) % 1.0
    ok = (phase > 0.02) & (phase < 0.98) & (np.abs(phase - 0.5) > 0.02)  # away from stripe boundaries
    f = stripe_profile(x, spec)
    assert np.array_equal(stripe_profile(2 * x, spec)[ok], f[ok])  # f(2x) = f(x)
    assert np.array_equal(stripe_profile(np.sqrt(2) * x, spec)[ok], 1 - f[ok])  # f(sqrt2 x) = 1 - f(x)
    assert stripe_profile(0.99 * R, spec) == 0.0 and stripe_profile(0.6 * R, spec) == 1.0
    assert stripe_profile(1.01 * R, spec) == 1.0


def test_render_and_svg():
    spec = LandmarkSpec()
    img = render_landmark(13, spec, px_per_m=1000)
    assert img.shape == (320, 420) and img.dtype == np.uint8
    assert img.min() == 20 and img.max() == 235
    # the outer black stripe and a bar code guard are dark, the margin is white
    x0, y0 = spec.card_origin
    assert img[int((0 - y0) * 1000), int((0.95 * spec.half_width - x0) * 1000)] == 20
    assert img[5, 5] == 235
    yb = int((spec.bar_centre_y - y0) * 1000)
    assert img[yb, int((-0.97 * spec.half_width - x0) * 1000)] == 20
    r = reflectance(np.array([0.0]), np.array([-1.0]), 13, spec)
    assert r[0] == 1.0
    svg = landmark_svg(13, spec)
    assert svg.startswith("<svg") and svg.count("<rect") == 1 + 2 * spec.octaves + 1 + int(encode_bits(13, spec).sum())


def test_bad_inputs():
    with pytest.raises(InputError, match="0..63"):
        encode_bits(64, LandmarkSpec())
    with pytest.raises(InputError):
        render_landmark(1, px_per_m=5)
    with pytest.raises(ConfigError):
        LandmarkSpec(half_width=0)
    with pytest.raises(ConfigError):
        LandmarkSpec(octaves=1)


@pytest.mark.parametrize("px_per_m", [None, 1000, 3000])
def test_detect_finds_the_card_that_make_wrote(tmp_path, capsys, px_per_m):
    """``landmarks make`` then ``landmarks detect`` on the very PNG: the id, and the centre where the
    card puts it (landmark origin at card pixel x * px_per_m - 0.5). At the default 2000 px/m the
    pattern's half width is 360 px, beyond the 322 px one scan level reaches; it failed before the
    detector searched halvings."""
    import json

    from stereoslam.cli.main import main
    from stereoslam.io.images import read_image

    spec = LandmarkSpec()
    out = tmp_path / "card.png"
    args = ["landmarks", "make", "--id", "17", "--out", str(out)]
    assert main(args + ([] if px_per_m is None else ["--px-per-m", str(px_per_m)])) == 0
    capsys.readouterr()
    ppm = 2000.0 if px_per_m is None else px_per_m
    img = read_image(out)
    # the quiet zone: a white ring of the margin's width all round the written card
    m = int(spec.margin * ppm) - 1
    ring = np.ones(img.shape, bool)
    ring[m:-m, m:-m] = False
    assert img[ring].min() == 235
    assert main(["landmarks", "detect", str(out), "--out", str(tmp_path / "d.json")]) == 0
    (det,) = json.loads((tmp_path / "d.json").read_text())["landmarks"]
    x0, y0 = spec.card_origin
    assert det["id"] == 17
    np.testing.assert_allclose(det["centre_uv"], [-x0 * ppm - 0.5, -y0 * ppm - 0.5], atol=0.5)
    np.testing.assert_allclose(det["stripe_length_px"], [spec.pattern_height * ppm] * 2, atol=1.0)
