"""Fused, compiled closed-loop kernel: the fast simulation path.

The block path (:func:`~crane_control.closed_loop` run by
:func:`~crane_control.simulate_hybrid`) evaluates a ``ct.interconnect``
system through Python at every right-hand-side call.  This package fuses the
same closed loop into one scalar right-hand side that calls the shared
equations of :mod:`crane_control.equations` (so there is no second copy of
the model) and integrates a run, with the exact stick-slip events, in
compiled chunks:

* :mod:`~crane_control.kernel.packing`: :func:`pack_loop` packs a scenario,
  its designs and the method into flat arrays (:class:`PackedLoop`);
* :mod:`~crane_control.kernel.loop`: :func:`loop_rhs` / :func:`loop_outputs`,
  the fused right-hand side and outputs in the state and output order of
  :func:`~crane_control.closed_loop`;
* :mod:`~crane_control.kernel.rk`: the resumable event-driven Runge-Kutta
  integrator (scipy's ``"RK45"`` and ``"DOP853"`` ported with their step
  control), split into its named steps;
* :mod:`~crane_control.kernel.driver`: :func:`simulate_fast`, returning a
  :class:`~crane_control.response.CraneResponse`.

With ``CRANE_CONTROL_NO_NUMBA=1`` the same functions run as plain Python
(slow, but the same arithmetic).
"""

from .._jit import NUMBA_ENABLED
from .driver import (
    CHUNK_STEPS,
    FastSimulationError,
    KernelRun,
    default_max_steps,
    fused_outputs,
    fused_rhs,
    run_packed,
    simulate_fast,
    travel_bound,
)
from .loop import loop_outputs, loop_rhs
from .packing import LAW_CODES, S_KTJ, PackedLoop, pack_loop
from .rk import ERROR_MESSAGES, SOLVERS, run_chunk

__all__ = [
    "PackedLoop", "FastSimulationError", "KernelRun", "pack_loop", "loop_rhs", "loop_outputs", "run_chunk",
    "run_packed", "fused_rhs", "fused_outputs", "simulate_fast", "travel_bound", "default_max_steps",
    "SOLVERS", "ERROR_MESSAGES", "LAW_CODES", "S_KTJ", "CHUNK_STEPS", "NUMBA_ENABLED",
]
