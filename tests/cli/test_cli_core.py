"""The CLI shell: version, info, exit codes, one-line errors, eval-disparity."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.io.pfm import write_disparity


def test_version_and_info(capsys):
    assert main(["--version"]) == 0
    assert "stereoslam 0.1.0" in capsys.readouterr().out
    assert main(["info", "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["numba_threads"] >= 1 and "opencv" in facts


def test_usage_error_exit_2(capsys):
    assert main(["no-such-command"]) == 2
    assert "No such command" in capsys.readouterr().err


def test_user_error_is_one_line_exit_2(tmp_path, capsys):
    rc = main(["eval-disparity", str(tmp_path / "a.pfm"), str(tmp_path / "b.pfm")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("stereoslam: error: PFM file not found")
    assert "Traceback" not in err


def test_eval_disparity_motorcycle(tmp_path, capsys, motorcycle):
    _, _, gt = motorcycle
    write_disparity(tmp_path / "gt.pfm", gt)
    assert main(["eval-disparity", str(tmp_path / "gt.pfm"), str(tmp_path / "gt.pfm"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["all"]["bad2.0"] == 0.0 and res["all"]["density"] == 100.0
    rng = np.random.default_rng(1)
    est = gt.copy()
    idx = np.flatnonzero(np.isfinite(gt))
    est.flat[rng.choice(idx, size=round(0.1 * idx.size), replace=False)] += 3.0
    write_disparity(tmp_path / "est.pfm", est)
    assert main(["eval-disparity", str(tmp_path / "est.pfm"), str(tmp_path / "gt.pfm")]) == 0
    out = capsys.readouterr().out
    assert "10.00" in out  # bad-2.0 over all GT pixels, printed in the table
    assert main(["eval-disparity", str(tmp_path / "est.pfm"), str(tmp_path / "gt.pfm"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["all"]["bad2.0"] == pytest.approx(10.0, abs=0.01)
