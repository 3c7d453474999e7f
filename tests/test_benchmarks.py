"""The benchmark scripts still run against the package (a smoke test; their figures are in benchmarks/).

The scripts reach into the kernel's compiled functions, so a change of a signature there breaks them without any
other test noticing; this imports every script and runs the baseline that calls the kernel's rhs directly.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_control.kernel import simulate_fast
from crane_control.scenario import paper_scenario

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name: str):
    # as `python benchmarks/<name>.py` does: the scripts import their shared machine_info module from there
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    spec = importlib.util.spec_from_file_location(f"_benchmark_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", sorted(p.stem for p in BENCHMARKS.glob("bench_*.py")))
def test_benchmark_script_imports(name):
    assert callable(_load(name).main)


def test_solve_ivp_baseline_runs_on_the_kernels_rhs_and_matches_the_kernel():
    """bench_simulation's solve_ivp-with-events baseline over the compiled rhs gives the kernel's trajectory."""
    sc = paper_scenario(horizon=1.5, n_points=301)
    out = _load("bench_simulation").solve_ivp_events(sc, "proposed")
    ref = simulate_fast(sc, "proposed")
    assert out["complete"] and ref.success
    np.testing.assert_allclose(out["x_p"], np.asarray(ref.outputs["x_p"]), rtol=0, atol=1e-9)


def test_pareto_slew_counter_replays_the_runners_slew_limit():
    """bench_cranebench_pareto's counter: its applied commands are the runner's, its count the limited steps."""
    pytest.importorskip("cranebench")
    from cranebench import run_single
    from cranebench.controllers import Controller
    from cranebench.reference import Manoeuvre
    from cranebench.runner import Campaign

    class Steps(Controller):  # 0 N, then a 5 kN step at 0.1 s: 1.6 kN per 10 ms, so 3 limited commands
        name = "steps"

        def __call__(self, t, x):
            return np.array([5000.0 if t >= 0.1 else 0.0, -4000.0 * 9.80665])

    counter = _load("bench_cranebench_pareto").SlewCounter(Steps())
    camp = Campaign(manoeuvre=Manoeuvre(t_total=0.5, t_ramp=0.5, distance=0.0), wind="none")
    _, (t, _, U) = run_single(counter, camp, None, 0)
    assert counter.limited == 3
    # the runner's applied command: 1.6 kN per 10 ms up to 5 kN, which the counter's replay ends on too
    steps = np.diff(U[:, 0])
    np.testing.assert_allclose(steps[steps > 0], [1600.0, 1600.0, 1600.0, 200.0])
    assert U[-1, 0] == counter._u[0] == 5000.0
