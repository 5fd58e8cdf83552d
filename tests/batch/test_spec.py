"""The grid spec of ``stereoslam batch``: expansion into tasks, and one clear line for bad input."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from stereoslam.batch.spec import expand_braces, load_spec
from stereoslam.cli.main import main
from stereoslam.errors import ConfigError


@pytest.fixture
def tree(tmp_path, write_scene):
    for i, name in enumerate(("cones", "teddy")):
        write_scene(tmp_path / "data" / "mb2003" / name, seed=i)
    return tmp_path


def _spec(folder: Path, text: str) -> Path:
    path = folder / "spec.toml"
    path.write_text(text)
    return path


def test_brace_ranges_and_lists():
    assert expand_braces("sim:room?seed={0..3}") == [f"sim:room?seed={i}" for i in range(4)]
    assert expand_braces("s{08..10}") == ["s08", "s09", "s10"]
    assert expand_braces("{2..0}") == ["2", "1", "0"]
    assert expand_braces("x{a,b}y{1..2}") == ["xay1", "xay2", "xby1", "xby2"]
    assert expand_braces("plain") == ["plain"]
    with pytest.raises(ConfigError, match="neither a range"):
        expand_braces("seed={x}")


def test_the_issue_form_gives_one_task_per_scene_spec_and_cell(tree):
    path = _spec(tree, 'sources = ["data/mb2003/*", "sim:room?frames=2&seed={0..1}", "data/mb2003/cones"]\n'
                 'task = "stereo-eval"\n[grid]\nmethod = ["sgm", "census"]\nmax_disparity = [32, 48]\n')
    spec = load_spec(path)
    mb = os.path.join(tree, "data", "mb2003")
    sources = [os.path.join(mb, "cones"), os.path.join(mb, "teddy"), "sim:room?frames=2&seed=0",
               "sim:room?frames=2&seed=1"]  # cones twice is one source
    assert spec.grid_keys == ["method", "max_disparity"]
    assert [(t.source, t.params) for t in spec.tasks] == [
        (s, {"method": m, "max_disparity": d}) for s in sources for m in ("sgm", "census") for d in (32, 48)]
    assert len({t.id for t in spec.tasks}) == 16
    assert [t.id for t in load_spec(path).tasks] == [t.id for t in spec.tasks]  # the same cell, the same id
    assert spec.tasks[0].root == os.path.join(mb, "cones") and spec.tasks[0].scene == "cones"
    assert spec.tasks[-1].scene is None


def test_tuple_fields_and_program_tasks(tree):
    spec = load_spec(_spec(tree, 'sources = ["data/mb2003/teddy"]\ntask = "stereo-eval"\n[grid]\n'
                           'method = ["census"]\ncensus_window = [[5, 5], [7, 5]]\n'))
    assert [t.params["census_window"] for t in spec.tasks] == [[5, 5], [7, 5]]
    spec = load_spec(_spec(tree, 'sources = ["sim:room?frames=3"]\ntask = "vo"\n[grid]\nmax_frames = [2, 3]\n'))
    assert [t.params for t in spec.tasks] == [{"max_frames": 2}, {"max_frames": 3}]
    assert spec.kind.primary == "ate_rmse_m"


BAD = [
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\nworkers = 3\n[grid]\nmethod = ["sgm"]\n',
     "unknown key(s) 'workers'"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n', "the [grid] is empty"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\n', "the [grid] is empty"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmethod = []\n', "grid.method is an empty list"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmethod = "sgm"\n', "must be a list of values"),
    ('sources = ["data/nothing/*"]\ntask = "stereo-eval"\n[grid]\nmethod = ["sgm"]\n', "matches nothing"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-evil"\n[grid]\nmethod = ["sgm"]\n', "unknown task 'stereo-evil'"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmethod = ["sgm"]\nP9 = [1]\n',
     "unknown SGMConfig field(s) P9"),
    ('sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmax_disparity = [64]\n', "needs a grid key 'method'"),
    ('sources = ["sim:room?seed={0..1}&colour=red"]\ntask = "stereo-eval"\n[grid]\nmethod = ["sgm"]\n', "colour"),
    ('sources = []\ntask = "vo"\n[grid]\nmax_frames = [3]\n', "sources must be a non-empty list"),
    ('sources = ["sim:room"]\ntask = "vo"\n[grid]\nsource = [3]\n', "reserved"),
    ('sources = ["sim:room"]\ntask = "vo"\n[grid]\nkeyframe_distance = [1]\n', "unknown VOConfig field"),
    ('sources = ["sim:room"\n', "not valid TOML"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_specs_get_one_line_and_exit_2(tree, capsys, text, message):
    rc = main(["batch", str(_spec(tree, text)), "-o", str(tree / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("stereoslam: error: ") and message in err[0], err
    assert not (tree / "out").exists()  # nothing ran


def test_a_missing_spec_and_contradictory_options(tree, capsys):
    assert main(["batch", str(tree / "missing.toml")]) == 2
    assert "batch spec not found" in capsys.readouterr().err
    path = _spec(tree, 'sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmethod = ["sad"]\n')
    assert main(["batch", str(path), "-o", str(tree / "out"), "--scheduler", "tcp://127.0.0.1:1", "-w", "2"]) == 2
    assert "with --scheduler the cluster has its own workers" in capsys.readouterr().err
    (tree / "afile").write_text("")
    assert main(["batch", str(path), "-o", str(tree / "afile" / "out")]) == 2
    assert "--out" in capsys.readouterr().err and not (tree / "afile").is_dir()


def test_an_unreachable_scheduler_is_one_line_after_the_timeout(tree, capsys):
    path = _spec(tree, 'sources = ["data/mb2003/*"]\ntask = "stereo-eval"\n[grid]\nmethod = ["sad"]\n')
    rc = main(["batch", str(path), "-o", str(tree / "out"), "--scheduler", "tcp://127.0.0.1:1",
               "--connect-timeout", "1.5", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith("stereoslam: error: cannot reach the Dask scheduler at tcp://127.0.0.1:1 within 1.5 s")
    assert not (tree / "out").exists()  # nothing written: the same command runs once the scheduler is up


def test_the_batch_command_lines(capsys):
    assert main(["batch", "--help"]) == 0
    out = capsys.readouterr().out
    assert "stereoslam batch SPEC.toml" in out and "report" in out and "run" in out
    assert main(["batch", "report", "--help"]) == 0
    assert "report.html" in capsys.readouterr().out


def test_the_benchmark_batch_is_20_middlebury_tasks_or_32_simulated(tmp_path, monkeypatch):
    from stereoslam.bench import batch as suite

    text, what = suite._spec_text(quick=False)
    spec = load_spec(_spec(tmp_path, text))
    if suite.REAL_DATA.is_dir():
        assert len(spec.tasks) == 20 and what.startswith("10 Middlebury scenes")
        assert {t.scene for t in spec.tasks} == {"tsukuba", "venus", "cones", "teddy", "Art", "Dolls", "Reindeer",
                                                 "Aloe", "Baby1", "Lampshade1"}
    monkeypatch.setattr(suite, "REAL_DATA", tmp_path / "absent")
    text, what = suite._spec_text(quick=False)
    spec = load_spec(_spec(tmp_path, text))
    assert len(spec.tasks) == 32 and "16 simulated scenes" in what
    assert [t.params["method"] for t in spec.tasks[:2]] == ["sgm", "census"]


def test_cells_go_largest_first_where_every_size_is_known(tmp_path, write_scene):
    from stereoslam.batch.run import largest_first
    from stereoslam.batch.tasks import cost_hint
    from stereoslam.io.images import write_image

    write_scene(tmp_path / "data" / "small", seed=0)  # 48 x 96
    big = tmp_path / "data" / "big"
    write_scene(big, seed=1)
    write_image(big / "im0.png", np.zeros((60, 100), np.uint8))  # only its header is read
    spec = load_spec(_spec(tmp_path, 'sources = ["data/small", "data/big", "sim:room?frames=3&size=64x48"]\n'
                                     'task = "stereo-eval"\n[grid]\nmethod = ["sgm", "census"]\n'))
    assert [cost_hint(t) for t in spec.tasks] == [48 * 96] * 2 + [60 * 100] * 2 + [64 * 48 * 3] * 2
    ordered = largest_first(spec.tasks)
    assert [(Path(t.source).name, t.params["method"]) for t in ordered] == [
        ("sim:room?frames=3&size=64x48", "sgm"), ("sim:room?frames=3&size=64x48", "census"),
        ("big", "sgm"), ("big", "census"), ("small", "sgm"), ("small", "census")]
    # one cell without a size (a sim spec without frames): the spec's order stays
    spec2 = load_spec(_spec(tmp_path, 'sources = ["data/small", "sim:room?size=64x48"]\n'
                                      'task = "stereo-eval"\n[grid]\nmethod = ["sgm"]\n'))
    assert cost_hint(spec2.tasks[1]) is None
    assert largest_first(spec2.tasks) == list(spec2.tasks)
    # not a PNG: no size
    (tmp_path / "data" / "small" / "im0.png").write_bytes(b"P5 96 48 255\n")
    assert cost_hint(spec.tasks[0]) is None
