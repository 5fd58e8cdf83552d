"""The command-line conventions, on every registered command (issue 16, items 11 and 12).

- ``--out`` has ``-o`` and ``--quiet`` has ``-q``; ``--json`` is a flag (JSON on stdout) and files go
  to ``--out``/``--report``; "stop after N frames" is ``--max-frames``, never ``--frames`` or
  ``--limit``; ``--version`` is the package's, not a command option; ``--help`` shows no ``<bool>``.
- Progress goes to stderr: plain lines when it is not a terminal, a bar when it is, nothing with -q.
- JSON is strict (``null``, never ``NaN``); the bench table fits 100 columns with one row per case.
"""

from __future__ import annotations

import json
import math
import re
import sys
import types
from pathlib import Path

import pytest
import typer

from stereoslam.bench import harness
from stereoslam.cli._console import ProgressReporter
from stereoslam.cli.main import build_app, main

ROOT = Path(__file__).resolve().parents[2]

#: ``--frames`` options that are not "stop after N frames", and why
NOT_MAX_FRAMES = {
    "sim room": "the length of the simulated sequence (the sim:room?frames=N key), not a cut of a source",
}


def _commands() -> dict[str, object]:
    """Every leaf command of the click tree, by its words (``"hw estimate"``)."""
    found = {}

    def walk(cmd, words):
        subs = getattr(cmd, "commands", None)
        if subs:
            for name, sub in subs.items():
                walk(sub, (*words, name))
        else:
            found[" ".join(words)] = cmd

    walk(typer.main.get_command(build_app()), ())
    return dict(sorted(found.items()))


COMMANDS = _commands()


def _problems(words: str, cmd) -> list[str]:
    bad = []
    for p in cmd.params:
        if p.param_type_name != "option":
            continue
        opts = set(p.opts) | set(p.secondary_opts)
        if "--out" in opts and "-o" not in opts:
            bad.append("--out without -o")
        if "--quiet" in opts and "-q" not in opts:
            bad.append("--quiet without -q")
        if "--json" in opts and not p.is_flag:
            bad.append("--json takes a value (it must be a flag: JSON on stdout; files go to --out)")
        if "--limit" in opts or ("--frames" in opts and words not in NOT_MAX_FRAMES):
            bad.append(f"{sorted(opts & {'--frames', '--limit'})[0]} (stop after N frames is --max-frames)")
        if "--version" in opts:
            bad.append("--version as a command option (it is the package version)")
    return bad


@pytest.mark.parametrize("words", list(COMMANDS))
def test_options_follow_the_conventions(words, capsys, monkeypatch):
    bad = _problems(words, COMMANDS[words])
    monkeypatch.setenv("COLUMNS", "120")
    assert main([*words.split(), "--help"]) == 0
    if "<bool>" in capsys.readouterr().out:
        bad.append("--help shows <bool>")
    assert not bad, f"stereoslam {words}: " + "; ".join(bad)


def test_the_checks_catch_a_bad_command():
    app = typer.Typer()

    @app.command()
    def bad(out: Path = typer.Option(None, "--out"), quiet: bool = typer.Option(False, "--quiet"),
            json_path: Path = typer.Option(None, "--json"), frames: int = typer.Option(None, "--frames"),
            limit: int = typer.Option(None, "--limit")):
        pass

    @app.command()
    def good(out: Path = typer.Option(None, "--out", "-o"), quiet: bool = typer.Option(False, "--quiet", "-q"),
             as_json: bool = typer.Option(False, "--json"), max_frames: int = typer.Option(None, "--max-frames")):
        pass

    group = typer.main.get_command(app)
    assert len(_problems("bad", group.commands["bad"])) == 5
    assert _problems("good", group.commands["good"]) == []


def test_help_shows_no_bool_type_for_flags(capsys, monkeypatch):
    """typer writes ``<bool>`` beside every flag, ``--help`` included; build_app removes it."""
    monkeypatch.setenv("COLUMNS", "120")
    assert main(["bench", "--help"]) == 0
    text = capsys.readouterr().out
    assert "<bool>" not in text and "--quick" in text and "<int" in text  # value options keep their type


# ---- progress -----------------------------------------------------------------------------------

def test_progress_plain_lines_on_stderr_and_nothing_when_quiet(capsys):
    with ProgressReporter("job", 4, unit="frames", every_s=0.0) as bar:
        for i in range(4):
            bar(i + 1, 4)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 4
    assert [ln.split(" (")[0] for ln in lines] == [f"job: {i}/4 frames" for i in range(1, 5)]
    with ProgressReporter("job", None, every_s=3600.0) as bar:  # slow lines: the count still ends the log
        for _ in range(3):
            bar.advance()
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("job: 3 frames (")
    with ProgressReporter("job", 4, quiet=True, every_s=0.0) as bar:
        bar(2, 4)
    assert capsys.readouterr() == ("", "")


def test_progress_bar_on_a_terminal(monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    with ProgressReporter("job", 5) as bar:
        bar(3, 5)
        task = bar._bar.tasks[0]
        assert (task.completed, task.total, task.description) == (3, 5, "job")
        bar(7)  # past an estimated total: the total follows
        assert bar._bar.tasks[0].total == 7
    assert not bar._bar.live.is_started


def test_sim_room_progress_and_quiet(tmp_path, capsys):
    assert main(["sim", "room", "--frames", "3", "--size", "64x48", "-o", str(tmp_path / "a")]) == 0
    out, err = capsys.readouterr()
    assert err.splitlines()[-1].startswith("sim room: 3/3 frames") and "wrote 3 frames" in out
    assert main(["sim", "room", "--frames", "3", "--size", "64x48", "-o", str(tmp_path / "b"), "-q"]) == 0
    assert capsys.readouterr().err == ""
    meta = json.loads((tmp_path / "b" / "sim.json").read_text())
    assert meta["frames"] == 3


# ---- strict JSON --------------------------------------------------------------------------------

def _strict(text: str):
    """Parse JSON, refusing NaN and Infinity (which Python's json would accept)."""
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def test_no_json_written_past_the_strict_writer():
    """Every JSON file and --json output goes through stereoslam.io.jsonfile (null for NaN)."""
    offenders = []
    for path in sorted((ROOT / "src" / "stereoslam").rglob("*.py")):
        if path.name == "jsonfile.py":
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if re.search(r"\bjson\.dumps?\(", line):
                offenders.append(f"{path.relative_to(ROOT)}:{n}")
    assert not offenders, "json.dump(s) outside io.jsonfile: " + ", ".join(offenders)


# ---- bench --------------------------------------------------------------------------------------

def _wide_result() -> harness.SuiteResult:
    """A suite with every width problem: long names, many columns, long text, NaN, None."""
    r = harness.SuiteResult("fake", machine={})
    for i in range(3):
        r.add(f"motorcycle shi-tomasi, Significant Points single code (aggregation {i})",
              **{f"metric_number_{k}_ms": 1000.0 / (k + 1) + i for k in range(22)},
              bad=float("nan"), missing=None, detail="rot10 93.0, rot30 94.4, scale0.8 90.8, scale1.25 98.3")
    r.add("short", ours_ms=1.5, peer_ms=3.0, ratio=0.5, peer="cv2.undistortPoints(EPS 1e-12)")
    r.ratios["a very long ratio name " * 6] = 0.5
    r.notes.append("a note " * 40)
    return r


def _table_rows(lines: list[str]) -> list[list[str]]:
    """The case names of each printed block (the rows under each ``----`` rule)."""
    blocks, rows = [], None
    for ln in lines:
        if ln.startswith("----"):
            rows = []
            blocks.append(rows)
        elif rows is not None and ln == "":
            rows = None
        elif rows is not None:
            rows.append(ln)
    return blocks


def test_bench_table_fits_100_columns_one_row_per_case():
    r = _wide_result()
    lines = harness.format_table(r)
    assert max(map(len, lines)) <= 100
    blocks = _table_rows(lines)
    assert len(blocks) >= 3  # 25 columns do not fit one block: the case column repeats
    wide = [b for b in blocks if len(b) == 3]
    assert wide and all(row.startswith("motorcycle shi-") for b in wide for row in b)
    assert sum(len(b) for b in blocks) == 3 * len(wide) + 1  # every case once per block of its table
    assert any("nan" in row for b in wide for row in b)
    text = "\n".join(lines)
    assert "rot10 93.0, rot30 94.4, scale0.8 90.8, scale1.25 98.3" in " ".join(text.split())  # in full below
    assert "ratios (ours / peer unless named otherwise):" in text and "notes:" in text


def _results_md_suites(path: Path) -> list[harness.SuiteResult]:
    """The case tables of RESULTS.md as results (cells as text; "–" is a metric not measured)."""
    out = []
    for m in re.finditer(r"<!-- suite:(\w+) -->(.*?)<!-- /suite:\1 -->", path.read_text(), re.S):
        r, cols = harness.SuiteResult(m.group(1), machine={}), None
        for ln in m.group(2).splitlines():
            cells = [c.strip() for c in ln.strip().strip("|").split("|")]
            if ln.startswith("| case |"):
                cols = cells[1:]
            elif ln.startswith("| ") and cols:
                r.add(cells[0], **{k: v for k, v in zip(cols, cells[1:], strict=False) if v != "–"})
        out.append(r)
    return out


def test_every_published_suite_table_fits_100_columns():
    suites = _results_md_suites(ROOT / "benchmarks" / "RESULTS.md")
    assert len(suites) >= 10
    for r in suites:
        lines = harness.format_table(r)
        assert max(map(len, lines)) <= 100, r.suite
        rows = [row for b in _table_rows(lines) for row in b]
        for c in r.cases:  # every case has its row (a long name keeps its start)
            assert any(row.startswith(c.name[:12]) for row in rows), (r.suite, c.name)


@pytest.fixture
def fake_suite(monkeypatch):
    """``stereoslam bench fake``: a suite module that returns :func:`_wide_result` case by case."""
    module = types.ModuleType("stereoslam.bench.fake")

    def run(ctx):
        src, r = _wide_result(), harness.SuiteResult("fake", machine={})
        for c in src.cases:
            r.add(c.name, **c.metrics)
        r.ratios, r.notes = src.ratios, src.notes
        return r

    module.run = run
    monkeypatch.setitem(sys.modules, "stereoslam.bench.fake", module)
    monkeypatch.setattr(harness, "available_suites", lambda: ["fake"])


def test_bench_json_flag_out_file_and_progress(fake_suite, tmp_path, capsys):
    out = tmp_path / "r" / "fake.json"
    assert main(["bench", "fake", "--quick", "--json", "-o", str(out)]) == 0
    stdout, err = capsys.readouterr()
    data = _strict(stdout)  # stdout holds the JSON and nothing else
    assert data == _strict(out.read_text())
    assert data["suite"] == "fake" and len(data["cases"]) == 4
    assert data["cases"][0]["metrics"]["bad"] is None  # NaN -> null
    assert err.splitlines()[-1].startswith("bench fake: 4 cases")  # progress counts the cases
    assert main(["bench", "fake", "--quick", "-q"]) == 0
    stdout, err = capsys.readouterr()
    assert err == "" and stdout.startswith("bench fake\n") and max(map(len, stdout.splitlines())) <= 100
    assert main(["bench", "list", "--json"]) == 0 and _strict(capsys.readouterr().out) == ["fake"]


def test_bench_progress_total_is_the_last_runs_case_count(fake_suite, tmp_path, capsys):
    md = tmp_path / "RESULTS.md"
    assert main(["bench", "fake", "--results", str(md), "-q"]) == 0
    assert harness.previous_case_count("fake", md) == 4 and harness.previous_case_count("other", md) is None
    capsys.readouterr()
    assert main(["bench", "fake", "--results", str(md)]) == 0
    assert capsys.readouterr().err.splitlines()[-1].startswith("bench fake: 4/4 cases")


def test_nan_metrics_stay_null_in_saved_results(tmp_path):
    r = _wide_result()
    data = _strict(harness.save_json(r, tmp_path / "x.json").read_text())
    assert data["cases"][0]["metrics"]["bad"] is None
    assert math.isclose(data["cases"][0]["metrics"]["metric_number_0_ms"], 1000.0)
