"""Campaign throughput: paired runs per second on 1 and 2 local workers.

Usage::

    python benchmarks/bench_campaign.py [--n 8] [--horizon 10] [--engine fast|blocks] [--chunk-size 2]
    python benchmarks/bench_campaign.py --interleave-with DIR [--runs 200]

``--interleave-with DIR`` measures the campaign path of one proposed run
(``simulate(engine="fast")`` plus ``metrics`` on a plant with masses and
friction drawn within ±10 % of Table 1, nominal design) for this checkout
and for the checkout ``DIR`` (e.g. a git worktree of the commit before a
change) in ONE process, alternating run by run, so that both see the same
load of a shared machine; it prints the CPU time per run of both, the
10,000-run projection, and whether the metrics are identical.

A "run" is one closed-loop simulation (one method on one sample) with its
metrics; a sample is a pair of runs.  The wall time includes designing the
nominal controller in each worker and, for 2 workers, starting the process
pool, i.e. what a user of ``run_campaign`` waits for.  Prints a Markdown
snippet.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from machine_info import describe

from crane_control.campaign import default_engine, run_campaign
from crane_control.scenario import paper_scenario


def _import_as(package_dir: Path, alias: str, where: Path):
    """Import the crane_control package in ``package_dir`` under the name ``alias`` (a copy in ``where``)."""
    shutil.copytree(package_dir, where / alias)  # with __pycache__: numba reuses its on-disk cache
    if str(where) not in sys.path:
        sys.path.insert(0, str(where))
    return importlib.import_module(alias)


def interleaved(other: str, runs: int) -> None:
    """The campaign path of ``runs`` proposed runs, this checkout and ``other`` alternating in one process."""
    import warnings

    warnings.simplefilter("ignore")
    here = Path(__file__).resolve().parent.parent / "crane_control"
    with tempfile.TemporaryDirectory() as tmp:
        pkgs = {"before": _import_as(Path(other).resolve() / "crane_control", "cc_before", Path(tmp)),
                "after": _import_as(here, "cc_after", Path(tmp))}
        env = {}
        for lab, pk in pkgs.items():
            sc = importlib.import_module(f"{pk.__name__}.scenario").paper_scenario()
            sc.designs()
            sim = importlib.import_module(f"{pk.__name__}.simulate").simulate
            met = importlib.import_module(f"{pk.__name__}.metrics").metrics
            met(sim(sc, "proposed", engine="fast"), sc)  # compiles (or loads the cache) outside the timing
            env[lab] = (sc, sim, met, importlib.import_module(f"{pk.__name__}.parameters").CraneParameters())
        draws = np.random.default_rng(1).uniform(0.9, 1.1, (runs, 5))
        cpu = {lab: [] for lab in env}
        rows = {lab: [] for lab in env}
        for d in draws:
            for lab, (sc, sim, met, base) in env.items():
                c0 = time.process_time()
                f_c = base.f_c * d[2]
                p = base.replace(m_p=base.m_p * d[0], m_t=base.m_t * d[1], f_c=f_c,
                                 f_s=max(f_c, base.f_s * d[3]), f_v=base.f_v * d[4])
                s_ = sc.replace(crane=p, design_crane=base)
                rows[lab].append(met(sim(s_, "proposed", engine="fast"), s_))
                cpu[lab].append(time.process_time() - c0)
    print(f"Campaign path, {runs} proposed runs on ±10 % plants, before = {other}, after = this checkout, "
          f"alternating in one process; load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}:\n")
    print("| | CPU per run: mean | median | best | 10,000 runs (mean) | 10,000 runs (median) |")
    print("|---|---:|---:|---:|---:|---:|")
    for lab, c in cpu.items():
        print(f"| {lab} | {np.mean(c) * 1e3:.2f} ms | {statistics.median(c) * 1e3:.2f} ms | {min(c) * 1e3:.2f} ms | "
              f"{np.mean(c) * 1e4:.0f} s | {statistics.median(c) * 1e4:.0f} s |")
    same = all(a.keys() == b.keys()
               and all(x == y or (x != x and y != y) for x, y in zip(a.values(), b.values(), strict=True))
               for a, b in zip(rows["before"], rows["after"], strict=True))
    print(f"\nRatio (mean) {np.mean(cpu['before']) / np.mean(cpu['after']):.2f}×; metrics identical: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interleave-with", default=None, metavar="DIR",
                    help="another checkout to measure against, alternating in one process (see above)")
    ap.add_argument("--runs", type=int, default=200, help="runs of --interleave-with")
    ap.add_argument("--n", type=int, default=8, help="samples (each = 2 runs)")
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated time [s] (paper: 10)")
    ap.add_argument("--engine", default=None, help="default: 'fast' when available, else 'blocks'")
    ap.add_argument("--chunk-size", type=int, default=2)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    if args.interleave_with:
        interleaved(args.interleave_with, args.runs)
        return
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
    print(f"Campaign throughput (`benchmarks/bench_campaign.py --n {args.n} --horizon {args.horizon:g}`), "
          f"engine `{engine}`, paper scenario with a {args.horizon:g} s horizon, nominal design, "
          f"chunk size {args.chunk_size}; {describe(('control', 'numpy', 'numba', 'dask'))}:\n")
    print("| workers | runs | wall time [s] | runs/s | failed runs |")
    print("|---:|---:|---:|---:|---:|")
    for w, runs, wall, rate, bad in rows:
        print(f"| {w} | {runs} | {wall:.1f} | {rate:.3g} | {bad} |")
    if len(rows) > 1:
        print(f"\nSpeed-up {rows[0][0]} -> {rows[-1][0]} workers: {rows[0][2] / rows[-1][2]:.2f}x; "
              "identical tables.")


if __name__ == "__main__":
    main()
