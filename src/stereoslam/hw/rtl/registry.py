"""The RTL blocks by name: where each class lives and how to build it from golden-model parameters.

:data:`RTL_BLOCKS` maps a block name to ``"module:Class"``; :func:`build_rtl` validates the
parameters with the golden model (the same :class:`~stereoslam.errors.ConfigError` as
:func:`stereoslam.hw.registry.make_block`) and constructs ``Class(width, height, config)``.
Modules are imported only when a block is built, so a block still being written does not break
the others.
"""

from __future__ import annotations

import importlib

from stereoslam.errors import ConfigError

__all__ = ["RTL_BLOCKS", "RTL_DEFAULT_PARAMS", "rtl_block_names", "rtl_class", "build_rtl", "golden_block_name"]

#: block name -> ``"module:Class"`` of its :class:`amaranth.lib.wiring.Component`
RTL_BLOCKS: dict[str, str] = {
    "sad": "stereoslam.hw.rtl.sad:SADRTL",
    "census": "stereoslam.hw.rtl.census:CensusRTL",
    "prewitt": "stereoslam.hw.rtl.prewitt:PrewittRTL",
    "harris": "stereoslam.hw.rtl.harris:HarrisRTL",
    "mldp": "stereoslam.hw.rtl.mldp:MLDPRTL",
    "residual": "stereoslam.hw.rtl.residual:ResidualRTL",
    "consistency": "stereoslam.hw.rtl.consistency:ConsistencyRTL",
}


#: config fields the CLI and the bench set unless told otherwise: the golden Harris defaults to float
#: arithmetic, which the RTL does not build
RTL_DEFAULT_PARAMS: dict[str, dict] = {"harris": {"arithmetic": "fixed"}}


def rtl_block_names() -> list[str]:
    """Names of the blocks that have RTL.

    Returns
    -------
    list of str
    """
    return list(RTL_BLOCKS)


def _check_name(name: str) -> None:
    if name not in RTL_BLOCKS:
        raise ConfigError(f"unknown RTL block {name!r}; known blocks: {', '.join(RTL_BLOCKS)}")


def golden_block_name(name: str) -> str | None:
    """The :mod:`stereoslam.hw.registry` block with the same golden model, or ``None`` (residual unit).

    Parameters
    ----------
    name : str

    Returns
    -------
    str or None
    """
    from stereoslam.hw.registry import block_names

    _check_name(name)
    return name if name in block_names() else None


def rtl_class(name: str) -> type:
    """The RTL class of block ``name``.

    Parameters
    ----------
    name : str
        A name in :data:`RTL_BLOCKS`.

    Returns
    -------
    type

    Raises
    ------
    ConfigError
        An unknown name (the message lists the known ones), or the ``hw`` extra missing.
    """
    from stereoslam.hw.rtl import require_amaranth

    _check_name(name)
    require_amaranth(f"the {name} RTL block")
    mod, cls = RTL_BLOCKS[name].split(":")
    return getattr(importlib.import_module(mod), cls)


def build_rtl(name: str, width: int, height: int, *, _fault: str | None = None, **params):
    """Build RTL block ``name`` for a ``width x height`` frame.

    Parameters
    ----------
    name : str
        A name in :data:`RTL_BLOCKS`.
    width, height : int
        Frame size, pixels (for the residual unit: the class's own meaning, see its docstring).
    _fault : str, optional
        A deliberately broken variant (the block module's ``FAULTS``), for tests.
    **params
        Fields of the golden block's config, as :func:`stereoslam.hw.registry.make_block`
        (``max_disparity`` exclusive).

    Returns
    -------
    component : amaranth.lib.wiring.Component
    config : frozen dataclass

    Raises
    ------
    ConfigError
        An unknown block or field, an impossible value (the golden model's message), or a
        hardware-only limit of the RTL.
    """
    cls = rtl_class(name)
    golden = golden_block_name(name)
    if golden is not None:
        from stereoslam.hw.registry import make_block

        _, config = make_block(golden, width, height, **params)
    else:
        config_cls = getattr(cls, "config_cls", None) or getattr(importlib.import_module(cls.__module__),
                                                                 "CONFIG_CLS", None)
        if config_cls is None:
            raise ConfigError(f"RTL block {name!r} names no config class")
        try:
            config = config_cls(**params)
        except TypeError as exc:
            raise ConfigError(f"bad parameters for RTL block {name!r}: {exc}") from None
    kw = {} if _fault is None else {"_fault": _fault}
    return cls(width, height, config, **kw), config
