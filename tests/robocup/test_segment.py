import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup.colour_table import ColourClass, ColourTable, load_colour_table
from stereoslam.robocup.hsi import kender_hue_numpy
from stereoslam.robocup.segment import segment_colours


def ref_segment(img, t: ColourTable):
    lut = {}
    for c in t.classes:
        for h in c.hues():
            lut[int(h)] = c.id
    out = np.zeros(img.shape[:2], np.uint8)
    for y in range(img.shape[0]):
        for x in range(img.shape[1]):
            r, g, b = (int(v) for v in img[y, x])
            i = (r + g + b) // 3
            if i > t.white:
                out[y, x] = t.white_id
            elif i < t.black:
                out[y, x] = t.black_id
            elif max(r, g, b) - min(r, g, b) < t.min_chroma:
                out[y, x] = 0
            else:
                out[y, x] = lut.get(int(kender_hue_numpy(r, g, b, t.hue_variant)), 0)
    return out


@pytest.mark.parametrize("variant", ["hexcone", "kender-paper"])
def test_segmentation_equals_reference(variant):
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    t = ColourTable(hue_variant=variant)
    assert np.array_equal(segment_colours(img, t), ref_segment(img, t))


def test_named_colours():
    t = ColourTable()
    img = np.array([[[250, 110, 20], [240, 240, 240], [40, 140, 50], [230, 210, 30], [40, 110, 220], [10, 10, 10],
                     [90, 90, 100], [200, 20, 30], [200, 30, 170]]], np.uint8)
    names = t.names()
    assert [names[int(c)] for c in segment_colours(img, t)[0]] == [
        "orange", "white", "green", "yellow", "light_blue", "black", "background", "red", "magenta"]


def test_toml_round_trip_and_errors(tmp_path):
    t = ColourTable(white=200, black=30, min_chroma=10)
    p = tmp_path / "t.toml"
    p.write_text(t.to_toml())
    assert load_colour_table(p) == t
    p.write_text('white = 200\n[classes.orange]\nid = 4\nhue = [9, 28]\n[classes.red]\nid = 3\nhue = [240, 10]\n')
    with pytest.raises(ConfigError, match=r"'orange' and 'red' overlap|'red' overlap"):
        load_colour_table(p)
    p.write_text('[classes.purple]\nid = 4\nhue = [9, 28]\n')
    with pytest.raises(ConfigError, match="unknown colour class 'purple'"):
        load_colour_table(p)
    p.write_text("white = [1]\n")
    with pytest.raises(ConfigError, match="integer"):
        load_colour_table(p)
    p.write_text("white = \n")
    with pytest.raises(ConfigError, match="TOML"):
        load_colour_table(p)
    with pytest.raises(InputError, match="not found"):
        load_colour_table(tmp_path / "missing.toml")


def test_table_validation():
    with pytest.raises(ConfigError, match="overlap"):
        ColourTable(classes=(ColourClass("red", 3, 250, 5), ColourClass("orange", 4, 5, 20)))
    with pytest.raises(ConfigError, match="share the id"):
        ColourTable(classes=(ColourClass("red", 1, 250, 5),))
    with pytest.raises(ConfigError, match="0..251"):
        ColourClass("red", 3, 250, 252)
    with pytest.raises(ConfigError, match="must not exceed"):
        ColourTable(white=10, black=20)
    with pytest.raises(InputError, match="unknown colour class 'pink'"):
        ColourTable().class_id("pink")
    with pytest.raises(InputError, match="grey image"):
        segment_colours(np.zeros((5, 5), np.uint8))
