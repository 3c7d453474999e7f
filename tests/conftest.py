"""Shared fixtures for the crane_control tests."""

import functools

import numpy as np
import pytest

from crane_control.parameters import CraneParameters

# A short run of each compiled engine, for both kinds of servo law: it compiles every kernel specialisation the
# suite uses and writes numba's on-disk cache.
_WARM_UP = """
import crane_control as cc
short = cc.paper_scenario().replace(horizon=0.05, n_points=11)
for method in ("proposed", "scheduled"):
    getattr(cc, {engine!r})(short, method)
{extra}"""
# With the continuous engine, the integrator's parts that the kernel's tests and Examples call on their own
# (each a compile of the whole model, about 14 s together): the sampled engine's compile takes as long again,
# so this fits in its shadow instead of on a worker.
_WARM_UP_PARTS = """
import numpy as np
from crane_control import equations as eq
from crane_control import kernel as kn
from crane_control.kernel.loop import model_rhs_inline
from crane_control.kernel.rk import dense_eval, locate_event, new_work, start_segment, tableau, take_step
packed = kn.pack_loop(cc.paper_scenario(), "conventional")
args, tab, work, mode = packed.args(), tableau("DOP853"), new_work(7), eq.MODE_SLIP_POS
y, f = np.array([0.0, 0.0, 0.6, 0.01, 0.0, 0.0, 0.0]), np.zeros(7)
ok, h, _ = start_segment(0.0, y, f, mode, args, tab, 1.0, 1e-8, 1e-10, 0.02, work)
step = take_step(0.0, y, f, h, mode, args, tab, 1.0, 1e-8, 1e-10, 0.02, np.inf, True, packed.f_s, y[3], 1.0, work)
locate_event(0.0, step[2], y[3], step[5], step[3], y, mode, packed.f_s, args, tab, work)
dense_eval(tab[0], step[2], 0.0, step[3], y, work[1], np.zeros(7))
kn.fused_rhs(packed, 0.1, y, "stick")
kn.fused_outputs(packed, 0.1, y, "stick")
model_rhs_inline(0.1, y, eq.MODE_STICK, args, np.zeros(7))
"""


def pytest_sessionstart(session):
    """Under pytest-xdist, compile the two fast engines once, in parallel, before the workers need them.

    numba compiles a kernel in each process that calls it first and only then writes its on-disk cache, so
    the workers and every notebook kernel started before that would compile the same two kernels again
    (about 45 s of CPU each).  Compiled here, one engine per subprocess, they load from the cache in every
    process of the run.  A plain run (no workers) compiles on first use, as a user's session does.
    """
    from crane_control._jit import NUMBA_ENABLED

    config = session.config
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None) or not NUMBA_ENABLED:
        return
    import subprocess
    import sys

    codes = [_WARM_UP.format(engine="simulate", extra=_WARM_UP_PARTS), _WARM_UP.format(engine="simulate_sampled",
                                                                                      extra="")]
    runs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True) for code in codes]
    for run in runs:
        _, err = run.communicate()
        if run.returncode:  # the tests that call the engine report it; the warm-up only saves time
            print(f"compiling the fast engines ahead of the tests failed:\n{err}", file=sys.stderr)


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist, hand out the longest tests first: the notebook executions, then the slow tests.

    The workers take tests in collection order as they become free, so a test of minutes collected late
    ends the run on one worker while the other waits; started first, it overlaps the short tests.  A
    plain run (no workers) keeps the file order: each module's tests stay together and its module-scoped
    fixtures are made once.
    """
    if not hasattr(config, "workerinput"):
        return

    def rank(item):
        if item.nodeid.startswith("tests/test_notebooks.py::test_notebook_executes"):
            return 0
        return 1 if item.get_closest_marker("slow") is not None else 2

    items.sort(key=rank)  # stable: the collection order within each rank


@pytest.fixture
def crane():
    """The default crane (the Table 1 defaults of CraneParameters)."""
    return CraneParameters()


@pytest.fixture
def rng():
    """A seeded generator, so that every failure can be reproduced."""
    return np.random.default_rng(20240611)


def holding_current(p):
    """Hoist current that holds the load static at gamma = 0: k_tl I_h = -m_p g (row 3)."""
    return -p.m_p * p.g / p.k_tl


@functools.cache
def derive_lagrange():
    """Equations of motion derived from the Lagrangian with sympy (see docs/errata.md).

    Independent of the package: it starts from the raw Table 1 fields. Returns a
    namespace with the symbols, the Euler-Lagrange left-hand sides ``EL`` (so that
    ``EL = Q``), ``M`` and ``f`` with ``M q'' = f``, the accelerations ``acc`` and the
    energy ``E = T + V``.
    """
    import types

    import sympy as sp

    t = sp.Symbol("t")
    fields = CraneParameters.field_names()
    par = {name: sp.Symbol(name, positive=True) for name in fields}
    I_t, I_h, F_n = sp.symbols("I_t I_h F_n", real=True)
    xi_f, ga_f, l_f = (sp.Function(n)(t) for n in ("xi", "gamma", "l"))
    q_f = [xi_f, ga_f, l_f]

    m_p, g = par["m_p"], par["g"]
    m_j1 = par["m_t"] + par["J_psi"] * par["K_gj"] ** 2 / par["r_jp"] ** 2  # m_j'
    k_tj = par["eta_gj"] * par["K_gj"] * par["eta_mj"] * par["K_tj"] / par["r_jp"]
    k_tl = par["eta_gz"] * par["K_gz"] * par["eta_mz"] * par["K_tz"] / par["r_r"]
    J_red = par["J_phi"] / par["r_r"] ** 2

    x_p = xi_f - l_f * sp.sin(ga_f)
    z_p = l_f * sp.cos(ga_f)  # measured downward from the jib
    T = (m_j1 * xi_f.diff(t) ** 2 / 2 + m_p * (x_p.diff(t) ** 2 + z_p.diff(t) ** 2) / 2
         + J_red * l_f.diff(t) ** 2 / 2)
    V = -m_p * g * l_f * sp.cos(ga_f)
    Lag = T - V
    Q = [k_tj * I_t - F_n, sp.Integer(0), k_tl * I_h]

    q = sp.symbols("xi gamma l", real=True)
    qd = sp.symbols("xi_dot gamma_dot l_dot", real=True)
    qdd = sp.symbols("xi_ddot gamma_ddot l_ddot", real=True)
    plain = {}
    for i in range(3):
        plain[q_f[i].diff(t, 2)] = qdd[i]
    for i in range(3):
        plain[q_f[i].diff(t)] = qd[i]
    for i in range(3):
        plain[q_f[i]] = q[i]

    def to_plain(expr):
        return sp.expand(sp.trigsimp(sp.expand(expr.subs(plain))))

    EL = [to_plain(Lag.diff(qf.diff(t)).diff(t) - Lag.diff(qf)) for qf in q_f]
    M = sp.Matrix(3, 3, lambda i, j: sp.diff(EL[i], qdd[j]))
    rest = [sp.expand(EL[i] - sum(M[i, j] * qdd[j] for j in range(3))) for i in range(3)]
    f = sp.Matrix([Q[i] - rest[i] for i in range(3)])
    acc = M.LUsolve(f)
    E = to_plain(T + V)
    return types.SimpleNamespace(
        sp=sp, par=par, q=q, qd=qd, qdd=qdd, I_t=I_t, I_h=I_h, F_n=F_n, Q=Q, EL=EL, M=M, f=f,
        acc=acc, E=E, m_j=m_j1 + m_p, k_tj=k_tj, k_tl=k_tl, m_l=m_p + J_red,
    )


@pytest.fixture(scope="session")
def lagrange():
    """The sympy derivation of :func:`derive_lagrange` (computed once)."""
    return derive_lagrange()


def lambdify_for(lagrange, p, exprs):
    """Substitute the fields of ``p`` and lambdify ``exprs`` in (q, q', I_t, I_h, F_n)."""
    sp = lagrange.sp
    subs = {sym: getattr(p, name) for name, sym in lagrange.par.items()}
    args = [*lagrange.q, *lagrange.qd, lagrange.I_t, lagrange.I_h, lagrange.F_n]
    return sp.lambdify(args, [sp.sympify(e).subs(subs) for e in exprs], modules="numpy")


# The paper scenario on the block path at rtol 1e-10 is the costliest simulation of the suite (about a minute
# for "proposed"). The kernel's whole-transfer pin needs it at that tolerance (see
# test_kernel.test_fast_matches_blocks_paper_scenario), and the paper's claims and the block path's
# self-convergence in test_simulate read the same runs. Tests that use it are marked
# ``xdist_group(PAPER_BLOCKS)`` so that ``--dist loadgroup`` simulates it in one worker only.
PAPER_BLOCKS = "paper_blocks"


@pytest.fixture(scope="session")
def paper_blocks():
    """``(scenario, {method: response})``: the paper scenario (exact stick-slip, 10 s) at rtol 1e-10, atol 1e-12,
    simulated once with ``engine="blocks"`` for "conventional" and "proposed"."""
    from crane_control.scenario import paper_scenario
    from crane_control.simulate import simulate

    scenario = paper_scenario().replace(rtol=1e-10, atol=1e-12)
    return scenario, {m: simulate(scenario, m, engine="blocks") for m in ("conventional", "proposed")}
