"""The monocular cases of the ``vo`` bench (``stereoslam.bench._vo_mono``): a smoke run on a few
frames (the figures themselves come from ``stereoslam bench vo``; no timed assertions)."""

from __future__ import annotations

import numpy as np

from stereoslam.bench import _vo_mono
from stereoslam.bench.harness import BenchContext, SuiteResult


def test_add_mono_cases_quick_adds_vo_and_slam_rows(monkeypatch):
    monkeypatch.setattr(_vo_mono, "QUICK_FRAMES", 14)
    result = SuiteResult("vo")
    _vo_mono.add_mono_cases(result, BenchContext(quick=True))
    names = [c.name for c in result.cases]
    assert names == ["room 320x240 14f mono VO (Sim(3)-aligned)",
                     "room 320x240 14f mono SLAM (Sim(3) graph, Sim(3)-aligned)"]
    for c in result.cases:
        m = c.metrics
        assert m["tracked_percent"] == 100.0 and m["keyframes"] >= 1
        assert np.isfinite(m["ate_sim3_percent"]) and m["sim3_scale"] > 0
        assert m["last_kf_scale_error"] is None or np.isfinite(m["last_kf_scale_error"])
    assert any("Sim(3) alignment" in n for n in result.notes)


def test_kitti_slice_is_skipped_with_a_note_when_absent(monkeypatch, tmp_path):
    monkeypatch.setattr(_vo_mono, "kitti_slice_dir", lambda: tmp_path / "nowhere")
    result = SuiteResult("vo")
    _vo_mono._kitti_cases(result)
    assert result.cases == [] and "skipped" in result.notes[0]
