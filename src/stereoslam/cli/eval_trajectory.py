"""``stereoslam eval-trajectory EST GT``: ATE, RPE, Sim(3) scale and KITTI t_rel/r_rel of a trajectory
(:mod:`stereoslam.slam.trajectory_eval`; the figures equal evo's ``evo_ape``/``evo_rpe``)."""

from __future__ import annotations

from pathlib import Path

import typer


def _fmt(x, spec=".4f") -> str:
    return "-" if x is None else format(x, spec)


def _print_report(r, est: Path, gt: Path) -> None:
    f = r.files
    lines = [
        f"eval-trajectory: {est} ({f['estimate_format']}, {r.n_estimate} poses) against {gt} "
        f"({f['ground_truth_format']}, {r.n_ground_truth} poses)",
        f"{r.n_matched} pairs within {r.max_diff_s:g} s; alignment {r.align}"
        + (f" (scale {r.scale:.6f})" if r.align == "sim3" else "")
        + f"; ground-truth path {r.path_length_m:.3f} m",
    ]
    for name, src in (("estimate", "estimate_times"), ("ground truth", "ground_truth_times")):
        if f[src] != "file":
            lines.append(f"{name} times: {f[src]}")
    lines.append(f"{'':22}{'rmse':>10}{'mean':>10}{'median':>10}{'std':>10}{'max':>10}{'n':>6}")

    def row(label, s):
        if s is None:
            return
        lines.append(f"{label:22}" + "".join(f"{getattr(s, k):10.4f}" for k in ("rmse", "mean", "median", "std", "max"))
                     + f"{s.n:6d}")

    row("ATE (m)", r.ate_m)
    fr, me = r.rpe_frames, r.rpe_metres
    row(f"RPE {fr.delta:g} frame (m)", fr.trans_m)
    row(f"RPE {fr.delta:g} frame (deg)", fr.rot_deg)
    row(f"RPE {me.delta:g} m (m)", me.trans_m)
    row(f"RPE {me.delta:g} m (deg)", me.rot_deg)
    for rel in (fr, me):
        if rel.note:
            lines.append(f"RPE: {rel.note}")
    lines.append(f"ATE RMSE {r.ate_percent:.3f} % of the path; Sim(3) scale {_fmt(r.sim3_scale, '.6f')}"
                 + ("" if r.align == "sim3" else " (not applied)"))
    k = r.kitti
    if k.n_segments:
        lines.append(f"KITTI t_rel {k.t_rel_percent:.4f} %, r_rel {k.r_rel_deg_per_100m:.4f} deg/100 m "
                     f"({k.n_segments} segments of {k.lengths_m[0]:g}-{k.lengths_m[-1]:g} m, every "
                     f"{k.step_frames} frames)")
    else:
        lines.append(f"KITTI t_rel, r_rel: none ({k.note})")
    typer.echo("\n".join(lines))


def register(app: typer.Typer) -> None:
    from stereoslam.slam.trajectory_eval import ALIGNMENTS, FORMATS

    @app.command("eval-trajectory")
    def eval_trajectory(
        est: Path = typer.Argument(..., help="Estimated trajectory: TUM (t tx ty tz qx qy qz qw) or KITTI "
                                   "(12 numbers a line)."),
        gt: Path = typer.Argument(..., help="Ground truth: TUM, KITTI (poses/NN.txt; times from times.txt "
                                  "beside it or in sequences/NN/, else frame index at 10 Hz) or EuRoC "
                                  "state_groundtruth_estimate0/data.csv (moved to cam0 by its T_BS)."),
        align: str = typer.Option("se3", "--align", "-a", help=f"One of: {', '.join(ALIGNMENTS)} (evo's -a, -as, "
                                  "none)."),
        max_diff: float = typer.Option(0.01, "--max-diff", help="Largest time difference of an associated pair, "
                                       "seconds (evo's --t_max_diff)."),
        delta: int = typer.Option(1, "--delta", help="RPE distance in frames."),
        delta_m: float = typer.Option(1.0, "--delta-m", help="RPE distance in metres of path."),
        pairs_from_reference: bool = typer.Option(False, "--pairs-from-reference", help="Pick the per-metre RPE "
                                                  "pairs on the ground-truth path (default: the estimate's, as "
                                                  "evo)."),
        est_format: str = typer.Option("auto", "--est-format", help=f"One of: {', '.join(FORMATS)}."),
        gt_format: str = typer.Option("auto", "--gt-format", help=f"One of: {', '.join(FORMATS)}."),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the figures as strict JSON (.json)."),
        as_json: bool = typer.Option(False, "--json", help="Print the figures as JSON on stdout."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print no report."),
    ):
        """ATE (after se3/sim3/no alignment), RPE per frame and per metre, the Sim(3) scale and KITTI's
        t_rel (%) and r_rel (deg/100 m) over 100-800 m segments, equal to evo's on the same files."""
        from stereoslam._validate import check_output_file
        from stereoslam.slam.trajectory_eval import evaluate_files

        if out is not None:
            check_output_file(out, "--out", (".json",))
        res = evaluate_files(est, gt, est_format=est_format, gt_format=gt_format, align=align, max_diff=max_diff,
                             delta_frames=delta, delta_m=delta_m, pairs_from_reference=pairs_from_reference)
        report = res.as_dict()
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, report)
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(report)
        elif not quiet:
            _print_report(res, est, gt)
            if out is not None:
                typer.echo(f"wrote {out}")
