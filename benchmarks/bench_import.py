"""Benchmark of ``import crane_control`` against ``import control``, in fresh processes.

Measures, for this tree (and, with ``--before REV``, the package at a git revision checked out into a
temporary worktree), in fresh interpreter processes interleaved round by round:

* the wall time of ``python -c "import control"`` and of ``python -c "import crane_control"`` (interpreter
  start included, the same for both);
* in one process, ``import control`` and then ``import crane_control``: the wall and CPU time of each, so
  the second is the package's own cost on top of python-control's;
* which heavy optional modules (cvxpy, Clarabel, numba, dask, pandas, matplotlib, ...) are in
  ``sys.modules`` after ``import control`` alone and after ``import crane_control``.

It prints the minima and medians and writes them as the section "Import time" of
``benchmarks/RESULTS.md`` (replacing that section when it is there). The target is at most 0.3 s on top
of ``import control``.

Usage::

    python benchmarks/bench_import.py [--repeat N] [--before REV] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine_info import describe, load_average

DISTS = ("control", "numpy", "scipy", "matplotlib", "cvxpy", "clarabel", "numba", "pandas", "dask")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "RESULTS.md"
SECTION = "## Import time: `import crane_control` against `import control`"
TARGET = 0.3  # [s] on top of `import control`

#: Modules that a plain ``import crane_control`` should not load (matplotlib: unless python-control does).
HEAVY = ("cvxpy", "clarabel", "numba", "llvmlite", "dask", "distributed", "pandas", "pyarrow", "tqdm",
         "cranebench", "matplotlib", "matplotlib.pyplot")

PROBE = r"""
import json, sys, time
heavy = json.loads(sys.argv[1])
t0, c0 = time.perf_counter(), time.process_time()
import control
t1, c1 = time.perf_counter(), time.process_time()
after_control = [m for m in heavy if m in sys.modules]
import crane_control
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"control": t1 - t0, "control_cpu": c1 - c0, "extra": t2 - t1, "extra_cpu": c2 - c1,
                  "after_control": after_control, "after_crane_control": [m for m in heavy if m in sys.modules],
                  "file": crane_control.__file__}))
"""


def _env(tree: Path) -> dict[str, str]:
    # byte-compiled files written and used, as in an installed package
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return dict(env, PYTHONPATH=str(tree), MPLBACKEND="Agg")


def _wall(tree: Path, module: str) -> float:
    """Wall time [s] of a fresh ``python -c "import module"``."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", f"import {module}"], env=_env(tree), check=True,
                   cwd=tempfile.gettempdir())
    return time.perf_counter() - t


def _split(tree: Path) -> dict:
    """One fresh process: ``import control`` then ``import crane_control``, timed apart."""
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(HEAVY)], env=_env(tree), capture_output=True,
                         text=True, check=True, cwd=tempfile.gettempdir())
    run = json.loads(out.stdout.strip().splitlines()[-1])
    if not run["file"].startswith(str(tree)):
        raise RuntimeError(f"the probe imported {run['file']}, not the package in {tree}")
    return run


def _measure(tree: Path) -> dict[str, list]:
    """One round: both wall times and one split process."""
    split = _split(tree)
    return {"wall_control": [_wall(tree, "control")], "wall_crane_control": [_wall(tree, "crane_control")],
            **{k: [split[k]] for k in ("control", "control_cpu", "extra", "extra_cpu")},
            "after_control": split["after_control"], "after_crane_control": split["after_crane_control"]}


def _pool(rounds: list[dict[str, list]]) -> dict:
    out = dict(rounds[-1])
    for key in ("wall_control", "wall_crane_control", "control", "control_cpu", "extra", "extra_cpu"):
        values = [v for r in rounds for v in r[key]]
        out[key] = {"min": min(values), "median": statistics.median(values), "n": len(values)}
    return out


def _commit(rev: str = "HEAD") -> str:
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev], capture_output=True, text=True)
    if out.returncode != 0:
        return "unknown"
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--", "crane_control"],
                           capture_output=True, text=True).stdout.strip()
    return out.stdout.strip() + (" with uncommitted changes" if rev == "HEAD" and dirty else "")


def _seconds(stat: dict) -> str:
    return f"{stat['min']:.3f} / {stat['median']:.3f}"


def _section(rows: dict[str, dict], repeat: int, loads: tuple[str, str], command: str) -> str:
    lines = [
        SECTION,
        "",
        f"Machine: {describe(DISTS)}. Load average {loads[0]} before and {loads[1]} after (2 cores shared with "
        "other jobs: compare the rows of one run, and CPU times rather than wall times).",
        f"Command: `{command}`; {repeat} rounds, the configurations interleaved in each, every measurement "
        "in a fresh process. Times are minimum / median [s].",
        "",
        "| code | `python -c \"import control\"` | `python -c \"import crane_control\"` | "
        "`import control` in-process (CPU) | `import crane_control` on top of it | on top, CPU | "
        f"target ≤ {TARGET} s on top |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        met = "met" if r["extra"]["median"] <= TARGET else "not met"
        lines.append(f"| {name} | {_seconds(r['wall_control'])} | {_seconds(r['wall_crane_control'])} | "
                     f"{_seconds(r['control'])} ({_seconds(r['control_cpu'])}) | {_seconds(r['extra'])} | "
                     f"{_seconds(r['extra_cpu'])} | {met} (median) |")
    lines += ["", "Heavy modules in `sys.modules` (of " + ", ".join(f"`{m}`" for m in HEAVY) + "):", ""]
    for name, r in rows.items():
        added = [m for m in r["after_crane_control"] if m not in r["after_control"]]
        lines.append(f"- {name}: after `import control` "
                     f"{', '.join(r['after_control']) or 'none'}; `import crane_control` adds "
                     f"{', '.join(added) or 'none'}.")
    return "\n".join(lines) + "\n"


def _write(section: str) -> None:
    text = RESULTS.read_text() if RESULTS.exists() else "# Benchmarks\n"
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == SECTION), None)
    if start is None:
        RESULTS.write_text(text.rstrip("\n") + "\n\n" + section)
        return
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith(("# ", "## "))), len(lines))
    tail = "".join(lines[end:])
    RESULTS.write_text("".join(lines[:start]) + section + ("\n" + tail if tail else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9, help="rounds (fresh processes per configuration and kind)")
    ap.add_argument("--before", default=None, help="git revision measured as 'before' (default: none)")
    ap.add_argument("--no-write", action="store_true", help=f"print only; do not update {RESULTS.name}")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat must be a positive integer, got {args.repeat}")
    load0 = load_average()
    trees = {f"{_commit()} (this tree)": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.before:
            before = Path(tmp) / "before"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(before), args.before],
                           check=True, capture_output=True)
            trees = {f"{_commit(args.before)} (before)": before, **trees}
        try:
            for tree in trees.values():  # warm-up: write the byte-compiled files, fill the OS's file cache
                _split(tree)
            rounds: dict[str, list[dict]] = {name: [] for name in trees}
            for _ in range(args.repeat):  # interleaved, so that a change of the machine's load hits all alike
                for name, tree in trees.items():
                    rounds[name].append(_measure(tree))
        finally:
            if args.before:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(before)],
                               check=False, capture_output=True)
    rows = {name: _pool(r) for name, r in rounds.items()}
    command = "python benchmarks/bench_import.py" + (f" --repeat {args.repeat}" if args.repeat != 9 else "")
    command += f" --before {args.before}" if args.before else ""
    section = _section(rows, args.repeat, (load0, load_average()), command)
    print(section)
    if not args.no_write:
        _write(section)
        print(f"wrote the section to {RESULTS}")


if __name__ == "__main__":
    main()
