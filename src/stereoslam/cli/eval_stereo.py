"""``stereoslam eval-stereo ROOT --method M``: one matcher over every scene of a dataset tree
(:mod:`stereoslam.stereo.dataset_eval` finds the scenes and evaluates them)."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.stereo.dataset_eval import MAX_DISPARITY_RULE, evaluate_scenes, find_scenes, mean_rows

_COLUMNS = (("bad-1", "raw_bad1.0"), ("bad-2", "raw_bad2.0"), ("bad-4", "raw_bad4.0"), ("avgerr", "avgerr"),
            ("D1", "raw_d1"), ("dens", "density"), ("f.bad-2", "filled_bad2.0"), ("f.D1", "filled_d1"),
            ("ms", "ms"))
_REGION_TITLES = {"all": "all pixels with ground truth", "nonocc": "non-occluded pixels"}


def _print_table(rows: list[dict], means: list[dict], title: str) -> None:
    import sys

    from rich import box
    from rich.console import Console
    from rich.table import Table

    def cells(r):
        return [f"{r[k]:.0f}" if k == "ms" else f"{r[k]:.2f}" if k == "avgerr" else f"{r[k]:.1f}" for _, k in _COLUMNS]

    console = Console(width=None if sys.stdout.isatty() else 100)  # a log gets the whole table, not 80 columns
    console.print(title)
    for m in means:  # one table per region, "all" first
        table = Table(title=_REGION_TITLES.get(m["region"], m["region"]), box=box.SIMPLE_HEAD, pad_edge=False)
        table.add_column("scene", overflow="fold")
        table.add_column("D", justify="right", no_wrap=True)
        for head, _ in _COLUMNS:
            table.add_column(head, justify="right", no_wrap=True)
        for r in rows:
            if r["region"] == m["region"]:
                table.add_row(r["scene"], f"{r['max_disparity']}{'*' if r['max_disparity_from'] == 'gt' else ''}",
                              *cells(r))
        table.add_row(f"mean of {m['n_scenes']}", "", *cells(m), style="bold")
        console.print(table)
    console.print("bad-N and D1 (KITTI: error > 3 px and > 5 %) in % of GT pixels, raw: an invalid estimate is "
                  "bad; f. = after the background fill; avgerr in px over pixels with an estimate; dens = % of GT "
                  f"pixels with an estimate; ms = matcher time. D: searched [0, D), * = from the GT maximum "
                  f"({MAX_DISPARITY_RULE}).")


#: What ``--out`` writes, by suffix.
_REPORT_SUFFIXES = (".csv", ".json")


def _write_report(path: Path, report: dict) -> None:
    if path.suffix.lower() == ".json":
        from stereoslam.io.jsonfile import write_json

        write_json(path, report)
        return
    import csv

    from stereoslam._validate import writing

    keys = list(report["scenes"][0])
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
            w.writeheader()
            w.writerows(report["scenes"])
            w.writerows({"scene": f"mean of {m['n_scenes']}", **m} for m in report["mean"])


def register(app: typer.Typer) -> None:
    from stereoslam.stereo.methods import METHODS

    @app.command("eval-stereo")
    def eval_stereo(
        root: Path = typer.Argument(..., help="A Middlebury tree (folders with im0.png, im1.png, disp0GT.pfm) or a "
                                    "KITTI stereo training folder (image_2/, image_3/, disp_occ_0/), or a parent."),
        method: str = typer.Option("sgm", "--method", "-m", help=f"One of: {', '.join(METHODS)}."),
        max_disparity: int = typer.Option(None, "--max-disparity", "-D", help="Exclusive bound for every scene; "
                                          "else calib.txt's ndisp, else the smallest multiple of 16 above the "
                                          "scene's GT maximum."),
        param: list[str] = typer.Option(None, "--param", "-p", help="Method parameter KEY=VALUE (repeatable)."),
        out: Path = typer.Option(None, "--out", "-o", help="Write the report: .csv (one row per scene and region, "
                                 "then the means) or .json."),
        as_json: bool = typer.Option(False, "--json", help="Print the report as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no table."),
    ):
        """Run METHOD on every scene under ROOT: bad-1/2/4, avgerr, KITTI D1, density and ms per scene, raw
        (invalid = bad) and after the background fill, and their means."""
        import dataclasses

        from stereoslam._validate import check_output_file
        from stereoslam.cli._console import ProgressReporter, echo_json
        from stereoslam.cli._params import parse_param
        from stereoslam.stereo import make_config

        if out is not None:
            check_output_file(out, "--out", _REPORT_SUFFIXES)
        cfg = make_config(method, None, **dict(parse_param(p) for p in (param or [])))
        refs = find_scenes(root)
        with ProgressReporter("eval-stereo", len(refs), quiet=quiet, unit="scenes") as bar:
            rows = evaluate_scenes(refs, method, cfg, max_disparity, progress=bar)
        report = {"root": str(root), "method": method, "config": dataclasses.asdict(cfg),
                  "max_disparity_rule": MAX_DISPARITY_RULE, "scenes": rows, "mean": mean_rows(rows)}
        if out is not None:
            _write_report(out, report)
        if as_json:
            echo_json(report)
        elif not quiet:
            _print_table(rows, report["mean"], f"eval-stereo {method}: {len(refs)} scenes under {root}")
            if out is not None:
                typer.echo(f"wrote {out}")
