"""Synthesisable RTL of the streaming blocks, in Amaranth HDL (``pip install 'stereoslam[hw]'``).

Every block of :mod:`stereoslam.hw` that has a golden model gets a hardware twin here: an
:class:`amaranth.lib.wiring.Component` ``XxxRTL(width, height, config)`` built from the golden
model's frozen config dataclass, taking one pixel per clock with valid/ready handshakes and
producing exactly the words the golden :class:`~stereoslam.hw.registry.BlockSpec` ``encode``
gives, in raster order.

Ports shared by every block: ``i_valid`` (in), ``i_ready`` (out), one ``i_<stream>`` data port
per golden input stream (``i_left``/``i_right`` or ``i_image``, 8 bits), ``o_valid`` (out),
``o_ready`` (in) and ``o_data`` (out, ``out_bits`` wide). A pixel is taken on a clock where
``i_valid & i_ready``; an output word leaves on a clock where ``o_valid & o_ready``. A block may
hold ``i_ready`` low while it flushes the last rows of a frame (vertical blanking).

Modules
-------
- :mod:`._window`: the shared streaming infrastructure (raster counters with flush, border
  logic of :data:`stereoslam.hw.stream.BORDER_MODES`, line buffers on
  :class:`amaranth.lib.memory.Memory`, window generator, output skid buffer, pipeline helpers);
- :mod:`.simulate`: :func:`~.simulate.simulate` (Amaranth's simulator, one pixel per clock,
  optional seeded back-pressure) and :func:`~.simulate.compare_to_golden`;
- :mod:`._wta`: the pipelined winner-take-all comparator tree (ties to the smaller disparity);
- blocks: :mod:`.sad` (:class:`~.sad.SADRTL`, D SAD processing elements, Kalomiros and
  Lygouras), :mod:`.census` (:class:`~.census.CensusRTL`, census transform and Hamming PEs,
  "Stereo Calculation of Significant Points Using a FPGA"), and the blocks of the other helpers.

Nothing outside this package imports it at module level; :func:`require_amaranth` gives the one
clear line when the ``hw`` extra is missing.
"""

from __future__ import annotations

from stereoslam.errors import ConfigError

HW_EXTRA_HINT = "needs the 'hw' extra: pip install 'stereoslam[hw]'"


def require_amaranth(what: str = "stereoslam.hw.rtl"):
    """Import :mod:`amaranth` or raise a one-line :class:`~stereoslam.errors.ConfigError`.

    Parameters
    ----------
    what : str
        What needs it, named in the message.

    Returns
    -------
    module
        The :mod:`amaranth` package.

    Raises
    ------
    ConfigError
        ``"<what> needs the 'hw' extra: pip install 'stereoslam[hw]'"`` when amaranth is absent.
    """
    try:
        import amaranth
    except ImportError:
        raise ConfigError(f"{what} {HW_EXTRA_HINT}") from None
    return amaranth


__all__ = ["HW_EXTRA_HINT", "require_amaranth"]
