"""The run report people can read: headers with units, tables that fit the page, colour bars on
disparity pictures, "filled" explained, links to the run's files and the evo commands that give
its ATE and RPE."""

from __future__ import annotations

import base64
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stereoslam.pipeline.report import FILLED_NOTE, Report, evo_commands, header

#: field names the demo's tables use -> what the page must show
DEMO_HEADERS = {
    "ate_rmse_cm": "ATE RMSE [cm]", "ate_pct_of_path": "ATE [% of path]", "path_m": "path length [m]",
    "rpe_cm_per_frame": "RPE [cm/frame]", "frames_tracked": "frames tracked",
    "ate_best_cm": "ATE RMSE, best particle [cm]",
    "fps": "frames/s", "updates_per_s": "particle updates/s", "room_bad2_pct": "room bad-2 [%]",
    "bad2_raw_pct": "bad-2 raw [%]", "bad2_filled_pct": "bad-2 filled [%]", "density_pct": "density [%]",
    "avgerr_px": "mean error [px]", "ms": "time [ms]", "mean_ms": "mean [ms]", "p90_ms": "90th percentile [ms]",
    "total_s": "total [s]", "share_pct": "share of time [%]", "bad1.0": "bad-1", "bad0.5": "bad-0.5",
}


def test_headers_are_words_with_units():
    for key, want in DEMO_HEADERS.items():
        assert header(key) == want, key


def test_table_html_has_readable_headers_and_fits_the_page():
    rep = Report("t")
    rep.table([{"method": "sad", "bad2_raw_pct": 12.5, "ms": 3.0}], headers={"method": "matcher"})
    page = rep.html()
    assert "<th>matcher</th><th>bad&#8209;2 raw [%]</th><th>time [ms]</th>" in page  # a non-breaking hyphen
    assert "bad2_raw_pct" not in page
    css = re.search(r"table\{([^}]*)\}", page).group(1)
    assert "max-width:100%" in css and "overflow-x:auto" in css


def test_wide_table_does_not_widen_the_page_in_chromium(tmp_path):
    from ._browser import _run, chromium

    rep = Report("wide")
    rep.table([{f"column_number_{k}_ms": 1234.5678 * k for k in range(30)}])
    p = rep.write(tmp_path / "report.html", link_files=False)
    probe = tmp_path / "probe.html"
    probe.write_text(p.read_text().replace("</body>", "<script>window.addEventListener('load', function () {"
                     "document.body.setAttribute('data-w', document.documentElement.scrollWidth);});</script></body>"))
    res = _run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--window-size=900,700",
                "--virtual-time-budget=3000", "--dump-dom", probe.as_uri()])
    m = re.search(r'data-w="(\d+)"', res.stdout)
    assert m, res.stderr[-300:]
    assert int(m.group(1)) <= 900  # the table scrolls inside itself; the page does not


def test_filled_is_explained_once_where_it_first_appears():
    rep = Report("t")
    rep.table([{"method": "sad", "bad2_raw_pct": 1.0}])
    assert FILLED_NOTE not in rep.html()  # no filled figures, no note
    rep.table([{"method": "sad", "bad2_raw_pct": 1.0, "bad2_filled_pct": 0.5}])
    rep.image(np.zeros((4, 4), np.uint8), "sad: 1 % raw, 0.5 % filled")
    page = rep.html()
    assert page.count("fill_holes_background") == 1
    assert page.index("bad&#8209;2 filled [%]") < page.index("fill_holes_background") < page.index("0.5 % filled")


def _inline_pngs(page: str) -> list[np.ndarray]:
    import cv2

    out = []
    for b64 in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page):
        img = cv2.imdecode(np.frombuffer(base64.b64decode(b64), np.uint8), cv2.IMREAD_COLOR)
        out.append(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
    return out


def test_disparity_pictures_carry_the_colour_bar():
    from stereoslam.io.colormap import colorize_disparity, disparity_picture

    d = np.tile(np.linspace(0, 40, 120, dtype=np.float32), (50, 1))
    d[:5] = np.nan
    rep = Report("t")
    rep.disparity(d, "sgm disparity", vmin=0, vmax=48)
    (img,) = _inline_pngs(rep.html())
    np.testing.assert_array_equal(img, disparity_picture(d, 0, 48))
    assert img.shape[0] > 50 + 30  # the bar and its lettering below the map
    np.testing.assert_array_equal(img[:50, :120], colorize_disparity(d, 0, 48))


def _run_folder(root: Path, with_gt: bool = True):
    """A run folder: an estimate in another world frame than its ground truth, and a cloud."""
    from stereoslam.geometry.lie import so3_exp
    from stereoslam.io.ply import write_ply
    from stereoslam.io.tum import write_tum

    rng = np.random.default_rng(3)
    n = 30
    G = np.tile(np.eye(4), (n, 1, 1))
    E = G.copy()
    for i in range(n):
        G[i, :3, :3] = so3_exp([0.0, 0.0, 0.05 * i])
        G[i, :3, 3] = [np.cos(0.05 * i), np.sin(0.05 * i), 0.1 * np.sin(0.3 * i)]
        noise = np.eye(4)
        noise[:3, :3] = so3_exp(rng.normal(0, 0.01, 3))
        noise[:3, 3] = rng.normal(0, 0.02, 3)
        E[i] = G[i] @ noise
    A = np.eye(4)
    A[:3, :3] = so3_exp([0.1, -0.2, 0.3])
    A[:3, 3] = [1.0, 2.0, 3.0]
    E = A @ E
    t = 0.1 * np.arange(n)
    write_tum(root / "vo" / "trajectory.tum", t, E)
    if with_gt:
        write_tum(root / "vo" / "groundtruth.tum", t, G)
    write_ply(root / "vo" / "cloud.ply", rng.normal(size=(10, 3)).astype(np.float32))
    return E, G


def test_report_links_its_files_and_gives_the_evo_commands(tmp_path):
    _run_folder(tmp_path)
    p = Report("run").write(tmp_path / "report.html")
    page = p.read_text()
    for rel in ("vo/trajectory.tum", "vo/groundtruth.tum", "vo/cloud.ply"):
        assert f"<a href='{rel}'>" in page
        assert (p.parent / rel).is_file()  # relative to the page
    assert "cd vo &amp;&amp; evo_ape tum groundtruth.tum trajectory.tum -a" in page
    assert "cd vo &amp;&amp; evo_rpe tum groundtruth.tum trajectory.tum --delta 1 --delta_unit f" in page
    assert "not written by this run" not in page
    # writing twice does not add the section twice
    assert Report("run").write(tmp_path / "report.html").read_text().count("<h2>Files</h2>") == 1


def test_evo_command_named_even_without_groundtruth(tmp_path):
    _run_folder(tmp_path, with_gt=False)
    page = Report("run").write(tmp_path / "report.html").read_text()
    assert "evo_ape tum groundtruth.tum trajectory.tum -a  # groundtruth.tum: not written by this run" in page
    assert Report("empty").write(tmp_path / "nothing" / "report.html").read_text().count("Files") == 0


def _evo_rmse(cmd: str, cwd: Path, home: Path) -> float:
    exe = Path(sys.executable).parent / cmd.split()[0]
    if not exe.is_file():
        pytest.skip("evo is not installed (pip install evo)")
    env = dict(os.environ, HOME=str(home), MPLBACKEND="Agg")  # evo writes its settings under ~/.evo
    res = subprocess.run([str(exe), *shlex.split(cmd)[1:]], cwd=cwd, capture_output=True, text=True,
                         timeout=120, env=env, check=False)
    m = re.search(r"rmse\s+([0-9.eE+-]+)", res.stdout)
    assert m, res.stdout[-500:] + res.stderr[-500:]
    return float(m.group(1))


def test_evo_on_the_run_folder_gives_the_package_ate_and_rpe(tmp_path):
    from stereoslam.geometry.trajectory import trajectory_error

    E, G = _run_folder(tmp_path)
    page = Report("run").write(tmp_path / "report.html").read_text()
    ape, rpe = evo_commands("trajectory.tum")
    assert ape in page and rpe in page
    m = trajectory_error(E, G)
    # evo prints 6 decimals
    assert abs(_evo_rmse(ape, tmp_path / "vo", tmp_path) - m.ate_rmse_m) < 2e-6
    assert abs(_evo_rmse(rpe, tmp_path / "vo", tmp_path) - m.rpe_trans_rmse_m) < 2e-6
