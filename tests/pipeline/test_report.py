"""The self-contained HTML report: inline images that load in a browser, and a page that is not blank."""

from __future__ import annotations

import numpy as np

from stereoslam.pipeline.report import Report

from ._browser import images_loaded, screenshot


def _report(tmp_path):
    rep = Report("test report", "made by the test")
    rep.heading("numbers")
    rep.table([{"metric": "ATE cm", "value": 2.5, "target": 3.0}], verdicts={"ATE cm": True})
    yy, xx = np.mgrid[0:120, 0:160]
    rep.image(np.dstack([xx * 1.5, yy * 2, 255 - xx]).astype(np.uint8), "gradient")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [0, 1, 4])
    rep.figure(fig, "a plot")
    return rep.write(tmp_path / "report.html")


def test_report_is_self_contained(tmp_path):
    p = _report(tmp_path)
    text = p.read_text()
    assert text.count("data:image/png;base64,") == 2
    assert "src='http" not in text and "src=\"http" not in text and "<link" not in text
    assert "class='ok'" in text


def test_report_renders_in_chromium(tmp_path):
    p = _report(tmp_path)
    n, ok = images_loaded(p, tmp_path)
    assert n == 2 and ok == 2
    shot = screenshot(p, tmp_path / "shot.png", size=(1000, 900))
    # not blank: many distinct colours and a real share of non-white pixels
    assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 200
    assert (shot.min(axis=2) < 200).mean() > 0.02
