"""Named streaming blocks: how to build each one and how its values become hardware words.

Each :class:`BlockSpec` knows the block's factory, its input streams (name, bit width) and the
encoding of its output values into unsigned words for HDL test vectors. Disparity outputs are
encoded as ``valid << dbits | d`` (``valid`` = 0 and ``d`` = 0 for an invalid pixel), with
``dbits`` the width of the largest searched disparity ``max_disparity - 1``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError
from stereoslam.hw.fixed_point import bits_for_unsigned


@dataclass(frozen=True)
class BlockSpec:
    """How to build and encode one streaming block.

    Attributes
    ----------
    name : str
    config_cls : type
        Frozen config dataclass of the block.
    factory : callable ``(width, height, config) -> StreamBlock``
    inputs : tuple of (str, int)
        Input stream names and bit widths.
    out_bits : callable ``config -> int``
    encode : callable ``(values ndarray, config) -> uint64 words``
    decode : callable ``(words, config) -> values``
    """

    name: str
    config_cls: type
    factory: Callable
    inputs: tuple
    out_bits: Callable
    encode: Callable
    decode: Callable
    encoding: str


def _disp_bits(config) -> int:
    return bits_for_unsigned(config.max_disparity - 1) + 1  # the largest d, plus the valid bit


def _disp_encode(values, config):
    v = np.asarray(values, np.int64)
    db = _disp_bits(config) - 1
    return np.where(v >= 0, (np.int64(1) << db) | v, 0).astype(np.uint64)


def _disp_decode(words, config):
    w = np.asarray(words, np.uint64).astype(np.int64)
    db = _disp_bits(config) - 1
    return np.where((w >> db) & 1, w & ((1 << db) - 1), -1).astype(np.int64)


def _plain(bits: int, encoding: str):
    """``(out_bits, encode, decode, encoding)`` of a block whose values are ``bits``-bit words."""
    def encode(values, config):
        return np.bitwise_and(np.asarray(values, np.int64), (np.int64(1) << bits) - 1).astype(np.uint64)

    return (lambda config: bits), encode, _plain_decode, encoding


def _plain_decode(values, config):
    return np.asarray(values, np.uint64).astype(np.int64)


@functools.cache
def _registry() -> dict[str, BlockSpec]:
    from stereoslam.hw.census import CensusBlock, CensusBlockConfig
    from stereoslam.hw.colour import ClassBlock, ColourConfig
    from stereoslam.hw.consistency import DISPARITY_STREAM_BITS, ConsistencyBlock, ConsistencyBlockConfig
    from stereoslam.hw.harris import HarrisBlock, HarrisBlockConfig
    from stereoslam.hw.mldp import MLDPBlock, MLDPBlockConfig
    from stereoslam.hw.prewitt import PrewittBlock, PrewittBlockConfig
    from stereoslam.hw.sad import SADBlock, SADBlockConfig

    disp = (_disp_bits, _disp_encode, _disp_decode, "valid<<dbits | disparity")
    return {
        "sad": BlockSpec("sad", SADBlockConfig, SADBlock, (("left", 8), ("right", 8)), *disp),
        "census": BlockSpec("census", CensusBlockConfig, CensusBlock, (("left", 8), ("right", 8)), *disp),
        "prewitt": BlockSpec("prewitt", PrewittBlockConfig, PrewittBlock, (("image", 8),),
                             *_plain(1, "1 = corner pixel after thinning")),
        "harris": BlockSpec("harris", HarrisBlockConfig, HarrisBlock, (("image", 8),),
                            *_plain(1, "1 = corner (threshold + 3x3 maximum)")),
        "mldp": BlockSpec("mldp", MLDPBlockConfig, MLDPBlock, (("left", 8), ("right", 8)), *disp),
        "colour": BlockSpec("colour", ColourConfig, ClassBlock, (("rgb", 24),),
                            *_plain(4, "4-bit colour class id after the majority filter")),
        "consistency": BlockSpec("consistency", ConsistencyBlockConfig, ConsistencyBlock,
                                 (("left", 1), ("right", 1), ("disparity", DISPARITY_STREAM_BITS)),
                                 *_plain(1, "1 = left corner whose disparity points at a right corner")),
    }


def block_names() -> list[str]:
    """Names of the blocks that have test-vector support.

    Returns
    -------
    list of str
    """
    return list(_registry())


def get_spec(name: str) -> BlockSpec:
    """The :class:`BlockSpec` of ``name``.

    Parameters
    ----------
    name : str
        Block name (:func:`block_names`).

    Returns
    -------
    BlockSpec

    Raises
    ------
    ConfigError
        An unknown name; the message lists the known ones.
    """
    reg = _registry()
    if name not in reg:
        raise ConfigError(f"unknown block {name!r}; known blocks: {', '.join(reg)}")
    return reg[name]


def make_block(name: str, width: int, height: int, **params):
    """Build block ``name`` for a ``width x height`` frame.

    Parameters
    ----------
    name : str
        Block name (:func:`block_names`).
    width, height : int
        Frame size, pixels.
    **params
        Fields of the block's config (e.g. ``min_disparity``, ``max_disparity``, ``window`` for
        ``"sad"``; ``max_disparity`` is exclusive, as in :func:`stereoslam.stereo.compute_disparity`).

    Returns
    -------
    block : StreamBlock
    config : frozen dataclass
        The block's config built from ``params``.

    Raises
    ------
    ConfigError
        An unknown block, an unknown field or an impossible value.
    """
    spec = get_spec(name)
    try:
        config = spec.config_cls(**params)
    except TypeError as exc:
        raise ConfigError(f"bad parameters for block {name!r}: {exc}") from None
    return spec.factory(width, height, config), config
