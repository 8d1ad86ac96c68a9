"""The cueing comparison's scores on both 6-DOF rigs: score per scenario × algorithm, with violations.

Runs :func:`motionbase.experiments.cueing_comparison.run_cueing_comparison` on ``electric-6dof`` and
``hydraulic-6dof`` (into ``--out``/<rig>, without the HTML report), or with ``--read`` reads the tables
a run wrote there (``motionbase experiment cueing-comparison --rig R --out DIR/R``), and prints per rig
the matrix of cue scores (0 perfect, 1 a motionless simulator; ``n✗``: n limit violations), the
winner per scenario, the cost per step of each algorithm (median over the scenarios, this machine) and
the done-when booleans.  Never fails on speed.

Usage::

    python benchmarks/cueing_comparison.py [--out DIR] [--read] [--duration S] [--scenarios a,b]
                                           [--algorithms a,b] [--spec ALGORITHM=SPEC ...]
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

from motionbase.experiments.cueing_comparison import DONE_WHEN, RIGS, run_cueing_comparison


def _rows(run_dir: Path) -> tuple[list[dict], dict]:
    with open(run_dir / "table.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return rows, json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))


def _cell(row: dict | None) -> str:
    if row is None:
        return "–"
    text = f"{float(row['score']):.3f}" if row["score"] else "–"
    return text + (f" {row['violations']}✗" if int(row["violations"]) else "")


def print_rig(rig: str, rows: list[dict], summary: dict) -> None:
    """The score matrix of one rig, its winners, the cost per step and the done-when booleans."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    names = list(dict.fromkeys(r["algorithm"] for r in rows))
    by = {(r["scenario"], r["algorithm"]): r for r in rows}
    width = max(11, *(len(n) for n in names))
    print(f"\n{rig}: cue score (lower is better; n✗ = n limit violations)")
    print(f"{'scenario':14s} " + " ".join(f"{n:>{width}s}" for n in names) + "  winner")
    for s in scenarios:
        cells = " ".join(f"{_cell(by.get((s, n))):>{width}s}" for n in names)
        print(f"{s:14s} {cells}  {summary.get('winners', {}).get(s) or '–'}")
    costs = [statistics.median(float(by[s, n]["us_per_step"]) for s in scenarios if (s, n) in by) for n in names]
    print(f"{'µs/step (med)':14s} " + " ".join(f"{c:>{width}.3g}" for c in costs))
    for a in summary.get("algorithms", []):
        if a.get("stand_in_for"):
            print(f"  {a['name']}: stand-in {a['spec']} for {a['stand_in_for']}")
    for key in DONE_WHEN:
        print(f"  {key}: {summary.get(key)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="cueing-comparison-bench", help="folder of the runs, one per rig")
    parser.add_argument("--read", action="store_true", help="read the runs in --out instead of running them")
    parser.add_argument("--duration", type=float, default=None, help="cap per scenario, s")
    parser.add_argument("--scenarios", default=None, help="comma-separated subset")
    parser.add_argument("--algorithms", default=None, help="comma-separated subset")
    parser.add_argument("--spec", action="append", default=[], help="ALGORITHM=SPEC stand-in (repeatable)")
    args = parser.parse_args()
    specs = dict(item.split("=", 1) for item in args.spec)
    for rig in RIGS:
        run_dir = Path(args.out) / rig
        if not args.read:
            run_cueing_comparison(
                run_dir,
                rig=rig,
                scenarios=None if args.scenarios is None else args.scenarios.split(","),
                algorithms=None if args.algorithms is None else args.algorithms.split(","),
                duration_s=args.duration,
                specs={k: v.replace("{rig}", rig) for k, v in specs.items()},
                report=False,
            )
        if not (run_dir / "table.csv").is_file():
            print(f"\n{rig}: no run in {run_dir}")
            continue
        rows, summary = _rows(run_dir)
        print_rig(rig, rows, summary)


if __name__ == "__main__":
    main()
