"""Campaign throughput: paired runs per second on 1 and 2 local workers.

Usage::

    python benchmarks/bench_campaign.py [--n 8] [--horizon 10] [--engine fast|blocks] [--chunk-size 2]

A "run" is one closed-loop simulation (one method on one sample) with its
metrics; a sample is a pair of runs.  The wall time includes designing the
nominal controller in each worker and, for 2 workers, starting the process
pool, i.e. what a user of ``run_campaign`` waits for.  Prints a Markdown
snippet.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from crane_control.campaign import default_engine, run_campaign
from crane_control.scenario import paper_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8, help="samples (each = 2 runs)")
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated time [s] (paper: 10)")
    ap.add_argument("--engine", default=None, help="default: 'fast' when available, else 'blocks'")
    ap.add_argument("--chunk-size", type=int, default=2)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    engine = args.engine or default_engine()
    base = paper_scenario(horizon=args.horizon, n_points=int(round(args.horizon / 0.005)) + 1)
    if engine == "fast":  # compile once outside the timing (numba caches to disk for the workers)
        run_campaign(1, 0, scenario=base, engine=engine, progress=False)
    rows, tables = [], []
    for w in args.workers:
        t0 = time.perf_counter()
        table = run_campaign(args.n, 0, scenario=base, engine=engine, chunk_size=args.chunk_size, workers=w,
                             progress=False)
        wall = time.perf_counter() - t0
        tables.append(table)
        runs = len(table)
        rows.append((w, runs, wall, runs / wall, int((table["status"] != "ok").sum())))
    for t in tables[1:]:
        assert t.equals(tables[0]), "tables differ between worker counts"
    cpu = os.cpu_count()
    print(f"Campaign throughput (`benchmarks/bench_campaign.py --n {args.n} --horizon {args.horizon:g}`), "
          f"engine `{engine}`, paper scenario with a {args.horizon:g} s horizon, nominal design, "
          f"chunk size {args.chunk_size}; {platform.processor() or platform.machine()}, {cpu} CPU(s), "
          f"Python {platform.python_version()}:\n")
    print("| workers | runs | wall time [s] | runs/s | failed runs |")
    print("|---:|---:|---:|---:|---:|")
    for w, runs, wall, rate, bad in rows:
        print(f"| {w} | {runs} | {wall:.1f} | {rate:.3g} | {bad} |")
    if len(rows) > 1:
        print(f"\nSpeed-up {rows[0][0]} -> {rows[-1][0]} workers: {rows[0][2] / rows[-1][2]:.2f}x; "
              "identical tables.")


if __name__ == "__main__":
    main()
