"""``stereoslam vo`` / ``stereoslam slam`` on a source folder of rendered images."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.cli.main import main


def test_vo_and_slam_commands_write_outputs(tmp_path):
    pytest.importorskip("stereoslam.sim.source")
    spec = "sim:room?frames=8&size=160x120&path=circle&rounds=2&rate=10"
    for cmd in ("vo", "slam"):
        out = tmp_path / cmd
        assert main([cmd, "--source", spec, "--out", str(out), "--quiet"]) == 0
        from stereoslam.io.tum import read_tum

        t, T = read_tum(out / "trajectory.tum")
        assert len(t) == 8 and np.isfinite(T).all()
        assert (out / "cloud.ply").is_file() and (out / "timing.json").is_file()


def test_bad_source_exits_2(tmp_path):
    assert main(["vo", "--source", str(tmp_path / "nothing"), "--out", str(tmp_path / "o")]) == 2
    assert main(["slam", "--source", str(tmp_path / "nothing"), "--out", str(tmp_path / "o")]) == 2


def test_package_exports():
    import stereoslam.slam.direct as d

    assert callable(d.run_vo) and d.VOConfig().levels == 5
    with pytest.raises(AttributeError):
        d.no_such_name  # noqa: B018
