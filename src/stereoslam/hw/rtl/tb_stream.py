"""cocotb testbench of every stereoslam RTL block: vectors in, every output word checked.

Drives the block's ``i_<stream>`` ports from the ``in_<stream>.hex`` files of a vector folder
(``manifest.json`` + ``$readmemh`` files, :func:`stereoslam.hw.vectors.write_vectors`), one word
per accepted clock (``i_valid & i_ready``), holds ``o_ready`` low on seeded random clocks, and
checks every output word (``o_valid & o_ready``) against ``out.hex`` and, for the frame blocks,
against :meth:`stereoslam.hw.vectors.GoldenModel.clock` fed the same pixels.

Settings (environment variables; :func:`stereoslam.hw.rtl.cocotb_bench.run_cocotb` sets them):

``TB_VECTORS``  the vector folder (default: this file's folder / ``vectors``)
``TB_RESULT``   where to write the JSON result (default: ``tb_result.json`` beside this file)
``TB_SEED``     seed of the stall and gap patterns (default 0)
``TB_STALL``    probability that ``o_ready`` is low on a clock (default 0.25)
``TB_GAP``      probability that no new input word is offered on a clock (default 0.1)
``TB_FRAMES``   frames streamed back to back, the vectors repeated (default 1)
``TB_GOLDEN``   ``1``: also check against ``GoldenModel.clock()`` (default 1 where it applies)

Ports (the stereoslam RTL contract): ``clk``, ``rst`` (synchronous, high), ``i_valid``,
``i_ready``, ``i_<stream>``..., ``o_valid``, ``o_ready``, ``o_data``.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import FallingEdge, ReadOnly

HERE = Path(__file__).resolve().parent


def _u(handle) -> int:
    """Unsigned value of a port; a value with X/Z bits raises ValueError."""
    v = handle.value
    to_u = getattr(v, "to_unsigned", None)
    return int(to_u() if to_u is not None else v)


def _settings() -> dict:
    env = os.environ
    return {
        "vectors": Path(env.get("TB_VECTORS", HERE / "vectors")),
        "result": Path(env.get("TB_RESULT", HERE / "tb_result.json")),
        "seed": int(env.get("TB_SEED", "0")),
        "stall": float(env.get("TB_STALL", "0.25")),
        "gap": float(env.get("TB_GAP", "0.1")),
        "frames": int(env.get("TB_FRAMES", "1")),
        "golden": env.get("TB_GOLDEN", "1") == "1",
    }


def _golden_words(manifest: dict, inputs: list, frames: int) -> list[int] | None:
    """Output words of ``GoldenModel.clock()`` over the input words, or None where it does not apply."""
    from stereoslam.hw.registry import block_names
    from stereoslam.hw.vectors import GoldenModel

    if manifest["block"] not in block_names():
        return None
    cfg = {k: (tuple(v) if isinstance(v, list) else v) for k, v in manifest["config"].items()}
    model = GoldenModel(manifest["block"], manifest["width"], manifest["height"], **cfg)
    out = []
    for _ in range(frames):
        model.reset()
        for words in zip(*inputs, strict=True):
            out.extend(model.clock(*(int(w) for w in words)))
    return out


@cocotb.test()
async def stream_vectors(dut):
    """Stream the vectors through the block with random stalls; every output word must match."""
    import json

    from stereoslam.hw.vectors import read_memh
    from stereoslam.io.jsonfile import write_json

    s = _settings()
    manifest = json.loads((s["vectors"] / "manifest.json").read_text())
    W, H = manifest["width"], manifest["height"]
    n = W * H
    inputs = [[int(w) for w in read_memh(s["vectors"] / i["file"])[:n]] for i in manifest["inputs"]]
    ports = [getattr(dut, f"i_{i['name']}") for i in manifest["inputs"]]
    expected = [int(w) for w in read_memh(s["vectors"] / manifest["output"]["file"])] * s["frames"]
    golden = _golden_words(manifest, inputs, s["frames"]) if s["golden"] else None
    rng = random.Random(s["seed"])
    latency = int(manifest.get("latency", {}).get("clocks", 0) or 0)
    n_in = n * s["frames"]
    max_cycles = int(4 * (n_in + len(expected)) / max(0.05, 1 - s["stall"]) + 8 * (latency + 2 * W) + 1000)

    Clock(dut.clk, 10, unit="ns").start()
    dut.rst.value = 1
    dut.i_valid.value = 0
    dut.o_ready.value = 0
    for p in ports:
        p.value = 0
    for _ in range(3):
        await FallingEdge(dut.clk)
    dut.rst.value = 0

    got: list[int] = []
    sent = 0
    offering = False
    cycles = 0
    first_out = None
    stalls = 0
    problem = None
    done_at = 0
    while len(got) < len(expected) + 1:
        await FallingEdge(dut.clk)
        if len(got) >= len(expected):
            # every word came: 4 more clocks with o_ready high, to catch a word too many
            if cycles >= done_at + 4:
                break
            ready = True
        else:
            ready = rng.random() >= s["stall"]
        if not ready:
            stalls += 1
        dut.o_ready.value = int(ready)
        if sent < n_in and (offering or rng.random() >= s["gap"]):
            offering = True
            k = sent % n
            dut.i_valid.value = 1
            for p, words in zip(ports, inputs, strict=True):
                p.value = words[k]
        else:
            dut.i_valid.value = 0
        await ReadOnly()
        cycles += 1
        try:
            if offering and _u(dut.i_ready):
                sent += 1
                offering = False
            if ready and _u(dut.o_valid):
                if first_out is None:
                    first_out = cycles
                got.append(_u(dut.o_data))
                if len(got) == len(expected):
                    done_at = cycles
        except ValueError as exc:
            problem = f"X/Z on a handshake or o_data at clock {cycles}: {exc}"
            break
        if cycles > max_cycles:
            problem = f"timed out after {cycles} clocks with {len(got)}/{len(expected)} words out, {sent}/{n_in} in"
            break

    def first_diff(ref):
        for i, (a, b) in enumerate(zip(got, ref, strict=False)):
            if a != b:
                f, r = divmod(i, n)
                return {"index": i, "frame": f, "row": r // W, "col": r % W, "got": a, "expected": b}
        return None

    mism = first_diff(expected)
    n_bad = sum(a != b for a, b in zip(got, expected, strict=False))
    gold_mism = first_diff(golden) if golden is not None else None
    if problem is None and len(got) > len(expected):
        problem = f"{len(got) - len(expected)} output word(s) more than the {len(expected)} expected"
    if problem is None and len(got) < len(expected):
        problem = f"{len(got)}/{len(expected)} output words"
    passed = problem is None and mism is None and n_bad == 0 and (golden is None or
                                                                  (gold_mism is None and golden == expected))
    result = {
        "passed": passed, "block": manifest["block"], "width": W, "height": H, "frames": s["frames"],
        "words": len(got), "expected_words": len(expected), "mismatches": n_bad, "first_mismatch": mism,
        "golden_checked": golden is not None, "golden_equals_out_hex": (golden == expected) if golden is not None
        else None, "golden_first_mismatch": gold_mism, "cycles": cycles, "first_output_cycle": first_out,
        "o_ready_low_clocks": stalls, "seed": s["seed"], "stall": s["stall"], "gap": s["gap"], "problem": problem,
    }
    write_json(s["result"], result)
    assert passed, f"{manifest['block']}: {problem or ''} first mismatch {mism or gold_mism}"
