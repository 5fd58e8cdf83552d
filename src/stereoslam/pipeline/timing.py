"""Per-stage timing of a run, written per frame and summarised at the end like the profile tables of
Boikos and Bouganis, "Semi-Dense SLAM on an FPGA SoC"."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.io.commit import track


class StageTimer:
    """Collects ``(frame, program, stage, ms)`` rows; optionally streams them to a CSV.

    The CSV is tracked by the run folder's commit record (:func:`stereoslam.io.commit.track`):
    in a resumed run, its committed rows are read back and new rows appended.
    """

    def __init__(self, csv_path: Path | None = None):
        self.rows: dict[str, list[float]] = {}
        self._fh = None
        if csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            if track(csv_path):
                for line in csv_path.read_text().splitlines()[1:]:
                    _, _, stage, ms = line.rsplit(",", 3)
                    self.rows.setdefault(stage, []).append(float(ms))
                self._fh = open(csv_path, "a")
            else:
                self._fh = open(csv_path, "w")
                self._fh.write("frame,program,stage,ms\n")

    def add(self, frame: int, program: str, stage: str, ms: float) -> None:
        """Record one stage's time on one frame (and append it to ``timings.csv``).

        Parameters
        ----------
        frame : int
        program : str
        stage : str
        ms : float
            Wall time in milliseconds.
        """
        self.rows.setdefault(stage, []).append(ms)
        if self._fh is not None:
            self._fh.write(f"{frame},{program},{stage},{ms:.3f}\n")

    def end_frame(self) -> None:
        if self._fh is not None:
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None and not self._fh.closed:
            self._fh.close()

    def table(self) -> list[dict]:
        """The per-stage summary.

        Returns
        -------
        list of dict
            One dict per stage: frames, mean/median/p90 ms, total s, share of the total in %.
        """
        total = sum(float(np.sum(v)) for v in self.rows.values()) or 1.0
        out = []
        for stage, v in self.rows.items():
            a = np.asarray(v)
            out.append({
                "stage": stage,
                "frames": int(a.size),
                "mean_ms": round(float(a.mean()), 3),
                "median_ms": round(float(np.median(a)), 3),
                "p90_ms": round(float(np.percentile(a, 90)), 3),
                "total_s": round(float(a.sum()) / 1e3, 3),
                "share_pct": round(100.0 * float(a.sum()) / total, 1),
            })
        return out

    def markdown(self) -> str:
        """The per-stage summary as a Markdown table (``timing.md``).

        Returns
        -------
        str
        """
        rows = self.table()
        lines = ["| stage | frames | mean ms | median ms | p90 ms | total s | share % |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['stage']} | {r['frames']} | {r['mean_ms']} | {r['median_ms']} | {r['p90_ms']} | "
                         f"{r['total_s']} | {r['share_pct']} |")
        return "\n".join(lines) + "\n"
