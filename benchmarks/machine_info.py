"""The machine line every benchmark writes next to its figures: CPU model, cores, platform, versions.

Imported by the ``bench_*.py`` scripts, which run as ``python benchmarks/bench_<name>.py`` (this directory is
then first on ``sys.path``).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
from pathlib import Path

__all__ = ["cpu_model", "describe", "load_average"]


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def describe(dists: tuple[str, ...] = ("control", "numpy", "scipy", "cvxpy", "clarabel")) -> str:
    """``"<cpu>, <n> logical cores, <platform>, Python <v>; <dist> <v>, ..."`` for the given distributions."""
    versions = []
    for dist in dists:
        try:
            versions.append(f"{dist} {importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{dist} not installed")
    return (f"{cpu_model()}, {os.cpu_count()} logical cores, {platform.platform()}, "
            f"Python {platform.python_version()}; " + ", ".join(versions))


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, as ``/proc/loadavg`` gives them (``"n/a"`` elsewhere)."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"
