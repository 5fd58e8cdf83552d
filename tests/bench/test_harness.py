"""The bench harness: timing statistics, memory, JSON and RESULTS.md sections."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stereoslam.bench import harness
from stereoslam.errors import InputError


def test_time_call_counts_and_jit():
    calls = []

    def fn():
        calls.append(1)

    t = harness.time_call(fn, repeat=5, warmup=2)
    assert len(calls) == 7 and t.n == 5 and t.median_ms >= 0 and t.jit_s >= 0
    with pytest.raises(InputError, match="repeat"):
        harness.time_call(fn, repeat=0)


def test_peak_memory_sees_numpy_allocation():
    m = harness.peak_memory(lambda: np.ones(4 * 2**20, np.uint8).sum())
    assert 3.9 < m["traced_mib"] < 6


def test_results_md_sections_replace_each_other(tmp_path):
    r1 = harness.SuiteResult("alpha")
    r1.add("case a", ms=1.5, bad=2)
    r1.ratios["a/peer"] = 0.5
    p = harness.write_results_md(r1, tmp_path / "RESULTS.md")
    r2 = harness.SuiteResult("beta")
    r2.add("case b", ms=3.0)
    harness.write_results_md(r2, p)
    r1.cases[0].metrics["ms"] = 9.25
    harness.write_results_md(r1, p)
    text = p.read_text()
    assert text.count("## alpha") == 1 and text.count("## beta") == 1
    assert "9.25" in text and "| case a | 9.25 | 2 |" in text and "1.5" not in text
    j = harness.save_json(r1, tmp_path / "r.json")
    data = json.loads(j.read_text())
    assert data["suite"] == "alpha" and data["cases"][0]["metrics"]["ms"] == 9.25
    assert set(data) >= {"suite", "machine", "cases", "ratios"}


def test_unknown_suite_lists_known():
    with pytest.raises(InputError, match="unknown benchmark suite 'nope'; known suites:"):
        harness.run_suite("nope", harness.BenchContext(quick=True))


def test_cpu_time_counts_calls_and_measures_work():
    calls = []

    def fn():
        calls.append(1)
        sum(i * i for i in range(20000))

    t = harness.cpu_time(fn, repeat=3, warmup=2)
    assert len(calls) == 5 and t.n == 3 and t.cpu_ms > 0 and t.wall_ms > 0 and t.jit_s >= 0
    t0 = harness.cpu_time(fn, repeat=2, warmup=0)
    assert len(calls) == 7 and t0.jit_s == 0.0
    with pytest.raises(InputError, match="repeat"):
        harness.cpu_time(fn, repeat=0)


def test_motorcycle_is_the_pair_the_suites_loaded_by_hand(motorcycle, motorcycle_rgb):
    from stereoslam.errors import ConfigError

    left, right, gt = harness.motorcycle()
    assert left.shape == right.shape == gt.shape == (500, 741) and left.dtype == np.uint8
    assert gt.dtype == np.float32 and np.isnan(gt).any() and left.flags.c_contiguous
    for ours, theirs in zip((left, right, gt), motorcycle, strict=True):  # bit for bit
        np.testing.assert_array_equal(ours, theirs)
    lrgb, rrgb, _ = harness.motorcycle("rgb")
    assert lrgb.shape == (500, 741, 3) and lrgb.flags.c_contiguous
    np.testing.assert_array_equal(lrgb, motorcycle_rgb[0])
    np.testing.assert_array_equal(rrgb, motorcycle_rgb[1])
    with pytest.raises(ConfigError, match="mode must be one of 'grey', 'rgb'"):
        harness.motorcycle("gray")
