"""Clock-by-clock simulation of an RTL block in Amaranth's simulator, and comparison with the
golden model.

:func:`simulate` drives any block with the shared ports (``i_valid``/``i_ready``, one
``i_<stream>`` per input stream, ``o_valid``/``o_ready``/``o_data``; see
:mod:`stereoslam.hw.rtl`) from an async testbench: one input pixel per clock in raster order,
frames back to back, optional seeded input bubbles and output back-pressure, and collects every
output word. :func:`compare_to_golden` runs the same frames through the golden model of
:mod:`stereoslam.hw.registry` and returns both word streams, so a test is one
``np.array_equal``.

Public API (stable): :class:`SimResult`, :func:`simulate`, :func:`compare_to_golden`.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module

import numpy as np

from stereoslam.errors import ConfigError, InputError, StereoSLAMError
from stereoslam.hw.rtl import require_amaranth

__all__ = ["SimResult", "build_component", "compare_to_golden", "simulate"]

# Fallback name -> "module:Class" map, used when the toolchain's registry is not importable.
_LOCAL_BLOCKS = {
    "sad": "stereoslam.hw.rtl.sad:SADRTL",
    "census": "stereoslam.hw.rtl.census:CensusRTL",
}


@dataclass(frozen=True)
class SimResult:
    """What :func:`simulate` saw.

    Attributes
    ----------
    words : (N,) uint64
        Every output word, in the order it left (``o_valid & o_ready``); an object array of
        Python ints when a word is wider than 64 bits.
    cycles : int
        Clocks simulated until the last output word left (that clock included).
    first_output_cycle : int
        Clock (0-based) on which the first output word left; -1 when none did.
    cycles_per_frame : float
        ``cycles / frames``.
    frame_end_cycles : tuple of int
        Clock on which the last word of each frame left; in steady state (no stalls) the
        difference of two entries is the block's clocks per frame.
    frames : int
        Frames streamed.
    """

    words: np.ndarray
    cycles: int
    first_output_cycle: int
    cycles_per_frame: float
    frame_end_cycles: tuple
    frames: int

    @property
    def steady_cycles_per_frame(self) -> float:
        """Clocks between the ends of consecutive frames (``cycles`` for a single frame)."""
        e = self.frame_end_cycles
        if len(e) < 2:
            return float(self.cycles)
        return (e[-1] - e[0]) / (len(e) - 1)


def _pattern(pattern, n_hint: int, rng: np.random.Generator, what: str):
    """A function ``cycle -> bool`` from None (always 1), a probability in (0, 1] or a 0/1 array
    (repeated)."""
    if pattern is None:
        return lambda c: True
    if np.isscalar(pattern):
        p = float(pattern)
        if not 0.0 < p <= 1.0:
            raise InputError(f"{what} as a probability must be in (0, 1]; got {p}")
        if p == 1.0:
            return lambda c: True
        draws = rng.random(max(n_hint, 1)) < p
        n = draws.size
        return lambda c: bool(draws[c % n])
    arr = np.asarray(pattern).astype(bool).ravel()
    if arr.size == 0 or not arr.any():
        raise InputError(f"{what} must contain at least one 1; got {arr.size} zeros")
    n = arr.size
    return lambda c: bool(arr[c % n])


def _frames_of(component, inputs: dict, frames: int):
    """Per input stream, the list of flat int frames; plus (W, H, n_frames)."""
    if not isinstance(inputs, dict) or not inputs:
        raise InputError(f"inputs must be a dict stream name -> array; got {type(inputs).__name__}")
    flat, shape, nf = {}, None, None
    for name, arr in inputs.items():
        a = np.asarray(arr)
        if a.ndim == 2:
            a = a[None]
        if a.ndim != 3:
            raise InputError(f"input {name!r} must be (H, W) or (F, H, W); got shape {np.asarray(arr).shape}")
        if shape is None:
            shape, nf = a.shape[1:], a.shape[0]
        elif a.shape[1:] != shape or a.shape[0] != nf:
            raise InputError(f"all inputs must have the same shape; got {a.shape} for {name!r}")
        if not hasattr(component, f"i_{name}"):
            raise InputError(f"{type(component).__name__} has no input port i_{name}")
        flat[name] = a
    W, H = int(shape[1]), int(shape[0])
    if hasattr(component, "width") and (component.width, component.height) != (W, H):
        raise InputError(f"{type(component).__name__} was built for {component.width}x{component.height} "
                         f"frames; got inputs of {W}x{H}")
    if nf == 1:
        n = int(frames)
        if n < 1:
            raise InputError(f"frames must be >= 1; got {frames}")
        seq = {k: [v[0]] * n for k, v in flat.items()}
    else:
        if frames not in (1, nf):
            raise InputError(f"frames={frames} disagrees with {nf} frames given")
        n = nf
        seq = {k: list(v) for k, v in flat.items()}
    words = {k: np.concatenate([f.reshape(-1) for f in v]).astype(np.int64).tolist() for k, v in seq.items()}
    return words, W, H, n


def simulate(component, inputs: dict, *, frames: int = 1, o_ready_pattern=None, max_cycles: int | None = None,
             i_valid_pattern=None, seed: int = 0, out_words_per_frame: int | None = None) -> SimResult:
    """Stream frames through an RTL block in Amaranth's simulator and collect its output words.

    Parameters
    ----------
    component : amaranth.lib.wiring.Component
        A block with the shared ports (``i_valid``, ``i_ready``, ``i_<stream>``, ``o_valid``,
        ``o_ready``, ``o_data``) and ``width``/``height`` attributes.
    inputs : dict of str -> ndarray
        Stream name (``"left"``, ``"right"``, ``"image"``...) -> ``(H, W)`` words (streamed
        ``frames`` times) or ``(F, H, W)`` (F different frames, back to back).
    frames : int
        Repetitions of 2-D inputs.
    o_ready_pattern : None, float or array of 0/1
        ``o_ready`` per clock: None = always 1, a probability (seeded by ``seed``), or a pattern
        repeated over the clocks.
    max_cycles : int, optional
        Give up after this many clocks (default: generous, from the frame size and patterns).
    i_valid_pattern : None, float or array of 0/1
        Input bubbles, like ``o_ready_pattern`` (``i_valid`` low on a 0).
    seed : int
        Seed of the random patterns.
    out_words_per_frame : int, optional
        Output words per frame (default ``W * H``).

    Returns
    -------
    SimResult

    Raises
    ------
    ConfigError
        amaranth is not installed (the ``hw`` extra).
    InputError
        Inputs that do not match the block's ports or frame size.
    StereoSLAMError
        The block did not produce all output words within ``max_cycles``.
    """
    require_amaranth("simulate")
    from amaranth.sim import Simulator

    try:
        words, W, H, n = _frames_of(component, inputs, frames)
    except InputError:
        component._MustUse__used = True  # rejected before simulation: no "never used" warning
        raise
    per_frame = W * H if out_words_per_frame is None else int(out_words_per_frame)
    total_in, total_out = W * H * n, per_frame * n
    rng = np.random.default_rng(seed)
    hint = 4 * (total_in + total_out) + 1024
    ready = _pattern(o_ready_pattern, hint, rng, "o_ready_pattern")
    ivalid = _pattern(i_valid_pattern, hint, rng, "i_valid_pattern")
    if max_cycles is None:
        max_cycles = 20 * (total_in + total_out) + 20 * (W + 64) * 16 + 10_000
    ports = [(getattr(component, f"i_{k}"), v) for k, v in words.items()]
    result: dict = {}

    async def bench(ctx):
        out: list[int] = []
        ends: list[int] = []
        n_in, cyc, first = 0, 0, -1
        ctx.set(component.i_valid, 0)
        ctx.set(component.o_ready, 0)
        while len(out) < total_out:
            if cyc >= max_cycles:
                break
            iv = n_in < total_in and ivalid(cyc)
            if iv:
                for port, vals in ports:
                    ctx.set(port, vals[n_in])
            ctx.set(component.i_valid, 1 if iv else 0)
            rd = ready(cyc)
            ctx.set(component.o_ready, 1 if rd else 0)
            if iv and ctx.get(component.i_ready):
                n_in += 1
            if rd and ctx.get(component.o_valid):
                out.append(int(ctx.get(component.o_data)))
                if first < 0:
                    first = cyc
                if len(out) % per_frame == 0:
                    ends.append(cyc)
            await ctx.tick()
            cyc += 1
        result.update(out=out, cycles=cyc, first=first, ends=ends, n_in=n_in)

    sim = Simulator(component)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    out = result["out"]
    if len(out) < total_out:
        raise StereoSLAMError(
            f"{type(component).__name__} gave {len(out)} of {total_out} output words in {result['cycles']} "
            f"clocks ({result['n_in']} of {total_in} input pixels taken); expected all within max_cycles="
            f"{max_cycles}")
    wide = any(w >> 64 for w in out)  # words wider than 64 bits stay Python ints
    return SimResult(words=np.asarray(out, dtype=object if wide else np.uint64), cycles=int(result["cycles"]),
                     first_output_cycle=int(result["first"]), cycles_per_frame=result["cycles"] / n,
                     frame_end_cycles=tuple(result["ends"]), frames=n)


def _rtl_class(name: str):
    try:
        from stereoslam.hw.rtl.registry import RTL_BLOCKS
    except ImportError:
        RTL_BLOCKS = {}
    target = dict(_LOCAL_BLOCKS, **RTL_BLOCKS).get(name)
    if target is None:
        raise ConfigError(f"no RTL for block {name!r}; known: {', '.join(sorted(dict(_LOCAL_BLOCKS, **RTL_BLOCKS)))}")
    mod, cls = target.split(":")
    return getattr(import_module(mod), cls)


def build_component(name: str, width: int, height: int, _fault: str | None = None, **params):
    """The RTL component of block ``name`` and its golden config (validated by the golden model).

    Parameters
    ----------
    name : str
        Block name (as :func:`stereoslam.hw.registry.get_spec`).
    width, height : int
        Frame size.
    _fault : str, optional
        A deliberately broken variant (see each block's module).
    **params
        Fields of the block's config.

    Returns
    -------
    component, config
    """
    require_amaranth("build_component")
    from stereoslam.hw.registry import make_block

    _, config = make_block(name, width, height, **params)
    cls = _rtl_class(name)
    kw = {} if _fault is None else {"_fault": _fault}
    return cls(width, height, config, **kw), config


def compare_to_golden(name: str, width: int, height: int, inputs: dict, *, frames: int = 1,
                      o_ready_pattern=None, i_valid_pattern=None, seed: int = 0, _fault: str | None = None,
                      return_result: bool = False, **params):
    """Run the same frames through the RTL (Amaranth simulator) and the golden model.

    Parameters
    ----------
    name : str
        Block name.
    width, height : int
        Frame size; the inputs must match it.
    inputs : dict of str -> ndarray
        Stream name -> ``(H, W)`` (repeated ``frames`` times) or ``(F, H, W)`` uint8 frames.
    frames : int
    o_ready_pattern, i_valid_pattern, seed
        As :func:`simulate`.
    _fault : str, optional
        Build the block's deliberately broken variant.
    return_result : bool
        Also return the :class:`SimResult`.
    **params
        Block configuration (the golden config's fields).

    Returns
    -------
    rtl_words, golden_words : (F·H·W,) uint64
        The RTL's output words and the golden spec's ``encode`` of the golden model's output, in
        raster order, frames concatenated. With ``return_result``, the :class:`SimResult` too.
    """
    from stereoslam.hw.registry import get_spec, make_block

    spec = get_spec(name)
    comp, config = build_component(name, width, height, _fault=_fault, **params)
    res = simulate(comp, inputs, frames=frames, o_ready_pattern=o_ready_pattern, i_valid_pattern=i_valid_pattern,
                   seed=seed)
    block, _ = make_block(name, width, height, **params)
    stacks = []
    for sname, _bits in spec.inputs:
        a = np.asarray(inputs[sname])
        stacks.append(a[None] if a.ndim == 2 else a)
    nf = stacks[0].shape[0]
    golden = []
    reps = frames if nf == 1 else 1
    for _ in range(reps):
        for f in range(nf):
            outv = block.run(*(s[f] for s in stacks))
            golden.append(np.asarray(spec.encode(outv, config), np.uint64).ravel())
    gold = np.concatenate(golden)
    if return_result:
        return res.words, gold, res
    return res.words, gold
