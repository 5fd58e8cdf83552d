"""The one KEY=VALUE parser of ``--param`` and ``--set``: syntax, typing per option, errors."""

from __future__ import annotations

import pytest

from stereoslam.cli._params import param_value, parse_param, parse_params, split_item, toml_value
from stereoslam.errors import ConfigError
from stereoslam.pipeline.config import parse_override


@pytest.mark.parametrize(("raw", "value"), [
    ("9", 9), ("-3", -3), ("2.5", 2.5), ("1e3", 1000.0), ("true", True), ("Yes", True), ("on", True),
    ("false", False), ("NO", False), ("off", False), ("9x7", (9, 7)), ("9X7", (9, 7)),
    ("cost", "cost"), (" sgm ", "sgm"), ("none", "none"), ("3x3x3", "3x3x3"), ("x9", "x9"),
])
def test_param_value_typing(raw, value):
    got = param_value(raw)
    assert got == value and type(got) is type(value)


def test_none_only_where_asked():
    # `lr_check=none` is a mode name of the dense matchers; hw block configs default optional fields to None
    assert param_value("none") == "none" and param_value("null") == "null"
    assert param_value("none", none=True) is None and param_value("NULL", none=True) is None
    assert parse_params(["acc_bits=none", "census_window=9x7"], none=True) == {"acc_bits": None,
                                                                             "census_window": (9, 7)}


def test_keys_become_field_names_and_later_wins():
    assert parse_param("census-window=9x7") == ("census_window", (9, 7))
    assert parse_param(" window = 5") == ("window", 5)
    assert parse_param("expr=a=b") == ("expr", "a=b")  # split at the first '='
    assert parse_params(["window=5", "window=7", "sigma=2.5"]) == {"window": 7, "sigma": 2.5}
    assert parse_params(None) == {} and parse_params([]) == {}


@pytest.mark.parametrize("bad", ["window", "=5", " =5", ""])
def test_malformed_item_names_option_and_item(bad):
    with pytest.raises(ConfigError, match=r"--param expects KEY=VALUE; got "):
        parse_params([bad])
    with pytest.raises(ConfigError, match=r"--set expects stage\.param=value; got "):
        split_item(bad, "--set", "stage.param=value")


def test_set_values_are_toml():
    assert toml_value("32") == 32 and toml_value('"sad"') == "sad" and toml_value("sad") == "sad"
    assert toml_value("[9, 7]") == [9, 7] and toml_value("true") is True and toml_value("9x7") == "9x7"
    assert parse_override("disparity.max_disparity=32") == ("disparity", "max_disparity", 32)
    assert parse_override("disparity.lr_check=none") == ("disparity", "lr_check", "none")
    for bad in ("method=sad", "disparity.=sad", ".method=sad", "disparity.method"):
        with pytest.raises(ConfigError, match=r"--set expects stage\.param=value; got"):
            parse_override(bad)


def test_the_three_param_options_share_the_parser():
    import stereoslam.cli.disparity as disparity
    import stereoslam.cli.features as features
    import stereoslam.cli.hw as hw

    assert disparity.parse_param is parse_param
    assert features.parse_params is parse_params and hw.parse_params is parse_params
