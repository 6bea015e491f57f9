"""The solver boundary: every MILP of camplace is solved here.

The binary programmes of the summed-occlusion and coverage solves go through cvxpy (the
only module of camplace that imports cvxpy); the robust solve's programme, built as
matrices, goes to HiGHS through :func:`scipy.optimize.milp` (:func:`solve_highs`).  Both
take a time limit [s] the same way (at least 1 ms) and write nothing to the console.
The cvxpy programme:

    minimise    c @ x
    subject to  sum(x) == k
                A @ x <= b              (cliques, cuts, a cost bound)
                z == G @ x, W @ z <= 1  (azimuth windows over groups of candidates)
                x binary

cvxpy (and scipy.optimize) is imported inside the functions, so that ``import camplace``
stays fast.  Nothing solver-shaped leaves this module: callers get index arrays and plain
numbers.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from camplace.errors import CamplaceError, ConfigError
from camplace.optimise import separation as sep

DEFAULT_SOLVER = "HIGHS"

# How each MILP solver that cvxpy drives takes a time limit [s].
_TIME_LIMIT_OPTION = {
    "HIGHS": lambda t: {"time_limit": float(t)},
    "SCIPY": lambda t: {"scipy_options": {"time_limit": float(t)}},
    "SCIP": lambda t: {"scip_params": {"limits/time": float(t)}},
    "GUROBI": lambda t: {"TimeLimit": float(t)},
    "CPLEX": lambda t: {"cplex_params": {"timelimit": float(t)}},
    "CBC": lambda t: {"maximumSeconds": max(1, int(np.ceil(t)))},
    "MOSEK": lambda t: {"mosek_params": {"MSK_DPAR_OPTIMIZER_MAX_TIME": float(t)}},
    "COPT": lambda t: {"TimeLimit": float(t)},
}

# Solve to (near) proven optimality: the default 1e-4 relative gap of HiGHS would let a
# layout 0.01 % worse than the best pass as optimal, and break exact ties arbitrarily.
_DEFAULT_OPTIONS = {
    "HIGHS": {"mip_rel_gap": 1e-7, "mip_abs_gap": 1e-9, "random_seed": 0},
    "SCIPY": {"scipy_options": {"mip_rel_gap": 1e-7}},
}

_banner_silenced = False


# Solvers cvxpy can drive on a MILP, for cvxpy versions without INSTALLED_MI_SOLVERS.
_KNOWN_MILP = ("HIGHS", "SCIPY", "SCIP", "GUROBI", "CPLEX", "CBC", "GLPK_MI", "MOSEK", "XPRESS", "COPT", "CUOPT")


def installed_milp_solvers() -> list[str]:
    """Names of the installed solvers that cvxpy can use for a MILP."""
    import cvxpy as cp

    try:
        from cvxpy.reductions.solvers.defines import INSTALLED_MI_SOLVERS
    except ImportError:  # pragma: no cover - older or newer cvxpy layouts
        return [s for s in cp.installed_solvers() if s in _KNOWN_MILP]
    return list(INSTALLED_MI_SOLVERS)


def takes_time_limit(solver: str | None) -> bool:
    """Whether the MILP solver (None: the default) can be given a time limit."""
    return (DEFAULT_SOLVER if solver is None else str(solver).upper()) in _TIME_LIMIT_OPTION


def resolve_solver(solver: str | None, time_limit: float | None = None) -> str:
    """The cvxpy name of the MILP solver to use (HiGHS by default); ConfigError if it is
    not installed or cannot take the time limit."""
    installed = installed_milp_solvers()
    if solver is None:
        if DEFAULT_SOLVER in installed:
            name = DEFAULT_SOLVER
        elif installed:
            name = installed[0]
        else:
            raise ConfigError("no MILP solver is installed for cvxpy: install highspy (pip install highspy)")
    else:
        name = str(solver).upper()
        if name not in installed:
            raise ConfigError(f"solver {solver!r} is not an installed MILP solver (installed: {', '.join(installed) or 'none'})")
    if time_limit is not None:
        if not (np.isfinite(time_limit) and time_limit > 0):
            raise ConfigError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
        if name not in _TIME_LIMIT_OPTION:
            raise ConfigError(f"time_limit is not supported with solver {name}")
    return name


def _silence_highs_banner() -> None:
    # HiGHS writes its copyright banner to the C-level stdout once per process, from the
    # first instance that logs with output on; cvxpy creates an instance (for its ``inf``)
    # before it passes any option.  Let a silent instance write it to nowhere first.
    global _banner_silenced
    if _banner_silenced:
        return
    _banner_silenced = True
    try:
        from highspy._core import _Highs

        h = _Highs()
        h.setOptionValue("log_to_console", False)
        h.addVar(0.0, 1.0)
    except Exception:  # pragma: no cover - only cosmetic
        pass


@dataclass(frozen=True)
class MilpResult:
    """Outcome of one solve.

    ``chosen``: sorted indices with x = 1 (None without a solution); ``status``:
    'optimal', 'time_limit' (a solution, not proven optimal) or 'infeasible';
    ``objective``: c @ x of ``chosen``; ``gap``: relative optimality gap (0 when proven
    optimal, NaN when the solver does not report it); ``time_s``: wall time including
    the model build; ``n_rows``, ``n_vars``: size of the model.
    """

    chosen: np.ndarray | None
    status: str
    objective: float
    gap: float
    time_s: float
    n_rows: int
    n_vars: int


def solve_binary(
    cost: np.ndarray,
    k: int,
    *,
    rows: sparse.spmatrix | None = None,
    rhs: np.ndarray | None = None,
    groups: sparse.spmatrix | None = None,
    windows: sparse.spmatrix | None = None,
    solver: str = DEFAULT_SOLVER,
    time_limit: float | None = None,
    presolve: bool = True,
) -> MilpResult:
    """Choose exactly ``k`` of ``n`` items minimising ``cost @ x`` under the constraints
    described in the module docstring.  ``rows``/``rhs``: extra ``A @ x <= b`` rows;
    ``groups`` (G, n) and ``windows`` (m, G): at most one chosen item per window of groups.
    ``presolve=False`` skips HiGHS's MIP presolve, which on the small, dense window
    models (a few hundred binaries) takes most of the time and removes little.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    cost = np.asarray(cost, dtype=float)
    n = len(cost)
    x = cp.Variable(n, boolean=True)
    constraints = [cp.sum(x) == k]
    n_rows = 1
    n_vars = n
    if rows is not None and rows.shape[0]:
        constraints.append(sparse.csr_matrix(rows) @ x <= np.asarray(rhs, dtype=float))
        n_rows += rows.shape[0]
    if windows is not None and windows.shape[0]:
        more, extra_rows, extra_vars, _ = _window_constraints(x, groups, windows)
        constraints += more
        n_rows += extra_rows
        n_vars += extra_vars
    problem = cp.Problem(cp.Minimize(cost @ x), constraints)

    options = _solver_options(solver, time_limit)
    if solver == "HIGHS" and not presolve:
        options["presolve"] = "off"
    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate" after a time limit: the status says it.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            solve_interruptibly(problem, solver=solver, verbose=False, **options)
    except _Abandoned:
        return MilpResult(None, "time_limit", np.nan, np.inf, time.perf_counter() - t0, n_rows, n_vars)
    except cp.error.SolverError as exc:
        if time_limit is not None:
            # Some interfaces fail instead of reporting "no solution within the limit".
            return MilpResult(None, "time_limit", np.nan, np.inf, time.perf_counter() - t0, n_rows, n_vars)
        raise CamplaceError(f"the MILP solver {solver} failed: {exc}") from exc
    elapsed = time.perf_counter() - t0

    status = problem.status
    infeasible = (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, getattr(cp.settings, "INFEASIBLE_OR_UNBOUNDED", "infeasible_or_unbounded"))
    if status in infeasible:
        return MilpResult(None, "infeasible", np.nan, np.nan, elapsed, n_rows, n_vars)
    extra = getattr(problem.solver_stats, "extra_stats", None)
    chosen = _chosen_items(x, n, k, status, extra, solver)
    if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and chosen is not None:
        gap = 0.0
        reported = getattr(extra, "mip_gap", None)
        if reported is not None and np.isfinite(reported):
            gap = max(0.0, float(reported))
        kind = "optimal"
    elif chosen is not None:
        reported = getattr(extra, "mip_gap", None)
        gap = float(reported) if reported is not None else np.nan
        kind = "time_limit"
    elif status == cp.USER_LIMIT:
        return MilpResult(None, "time_limit", np.nan, np.inf, elapsed, n_rows, n_vars)
    else:
        raise CamplaceError(f"the MILP solver {solver} returned status {status!r} without a solution")
    objective = float(cost[chosen].sum())
    return MilpResult(chosen, kind, objective, gap, elapsed, n_rows, n_vars)


@dataclass(frozen=True)
class CoverResult:
    """Outcome of one coverage solve (:func:`solve_cover`).

    ``chosen``: sorted item indices with x = 1 (None without a solution); ``status``:
    'optimal', 'time_limit' or 'infeasible'; ``objective``: the model's objective at
    ``chosen`` (NaN without one); ``bound``: the solver's lower bound on the model's
    optimum (its dual bound; equal to ``objective`` when proven optimal, -inf when the
    solver reports none); ``time_s``; ``n_rows``, ``n_vars``, ``n_nonzeros``: model size.
    """

    chosen: np.ndarray | None
    status: str
    objective: float
    bound: float
    time_s: float
    n_rows: int
    n_vars: int
    n_nonzeros: int


def solve_cover(
    rows_seen: sparse.spmatrix,
    rows_lost: sparse.spmatrix,
    need: np.ndarray,
    weight: np.ndarray,
    k: int,
    *,
    linear: np.ndarray | None = None,
    groups: sparse.spmatrix | None = None,
    windows: sparse.spmatrix | None = None,
    cliques: sparse.spmatrix | None = None,
    solver: str = DEFAULT_SOLVER,
    time_limit: float | None = None,
) -> CoverResult:
    """Choose exactly ``k`` of ``n`` items minimising the weight of the rows left short.

        minimise    weight @ u + linear @ x
        subject to  sum(x) == k
                    S_r @ x + need_r u_r >= need_r      (rows given by who sees them)
                    L_r @ x - need_r u_r <= k - need_r  (rows given by who loses them)
                    z == G @ x, W @ z <= 1;  C @ x <= 1  (separation)
                    x, u binary

    Row r fails (``u_r`` = 1) when fewer than ``need_r`` chosen items see it; given k
    chosen, "at least need seeing" is "at most k - need losing", so each row is written
    with whichever of its two sets is smaller (``rows_seen`` holds the rows given by
    their seeing items, ``rows_lost`` the others; ``need`` and ``weight`` run over the
    rows of ``rows_seen`` first, then ``rows_lost``).
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    rows_seen = sparse.csr_matrix(rows_seen, dtype=float)
    rows_lost = sparse.csr_matrix(rows_lost, dtype=float)
    n = rows_seen.shape[1]
    r1, r2 = rows_seen.shape[0], rows_lost.shape[0]
    need = np.asarray(need, dtype=float)
    weight = np.asarray(weight, dtype=float)
    x = cp.Variable(n, boolean=True)
    u = cp.Variable(r1 + r2, boolean=True) if r1 + r2 else None
    constraints = [cp.sum(x) == k]
    nnz = n
    objective = 0
    if r1:
        constraints.append(rows_seen @ x + cp.multiply(need[:r1], u[:r1]) >= need[:r1])
        nnz += rows_seen.nnz + r1
    if r2:
        constraints.append(rows_lost @ x - cp.multiply(need[r1:], u[r1:]) <= k - need[r1:])
        nnz += rows_lost.nnz + r2
    if u is not None:
        objective = weight @ u
    if linear is not None:
        objective = objective + np.asarray(linear, dtype=float) @ x
    n_rows = 1 + r1 + r2
    n_vars = n + r1 + r2
    if windows is not None and windows.shape[0]:
        more, extra_rows, extra_vars, extra_nnz = _window_constraints(x, groups, windows)
        constraints += more
        n_rows += extra_rows
        n_vars += extra_vars
        nnz += extra_nnz
    if cliques is not None and cliques.shape[0]:
        constraints.append(sparse.csr_matrix(cliques) @ x <= 1)
        n_rows += cliques.shape[0]
        nnz += cliques.nnz
    if isinstance(objective, int):
        objective = 0 * cp.sum(x)
    problem = cp.Problem(cp.Minimize(objective), constraints)
    options = _solver_options(solver, time_limit)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            solve_interruptibly(problem, solver=solver, verbose=False, **options)
    except _Abandoned:
        return CoverResult(None, "time_limit", np.nan, -np.inf, time.perf_counter() - t0, n_rows, n_vars, nnz)
    except cp.error.SolverError as exc:
        if time_limit is not None:
            return CoverResult(None, "time_limit", np.nan, -np.inf, time.perf_counter() - t0, n_rows, n_vars, nnz)
        raise CamplaceError(f"the MILP solver {solver} failed: {exc}") from exc
    elapsed = time.perf_counter() - t0
    status = problem.status
    extra = getattr(problem.solver_stats, "extra_stats", None)
    bound = -np.inf
    reported = getattr(extra, "mip_dual_bound", None)
    if reported is not None and np.isfinite(reported):
        bound = float(reported)
    infeasible = (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, getattr(cp.settings, "INFEASIBLE_OR_UNBOUNDED", "infeasible_or_unbounded"))
    if status in infeasible:
        return CoverResult(None, "infeasible", np.nan, np.inf, elapsed, n_rows, n_vars, nnz)
    chosen = _chosen_items(x, n, k, status, extra, solver)
    value = float(problem.value) if chosen is not None and problem.value is not None else np.nan
    if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and chosen is not None:
        kind = "optimal"
        if not np.isfinite(bound):
            bound = value
    elif chosen is not None or status == cp.USER_LIMIT:
        kind = "time_limit"
    else:
        raise CamplaceError(f"the MILP solver {solver} returned status {status!r} without a solution")
    return CoverResult(chosen, kind, value, bound, elapsed, n_rows, n_vars, nnz)


def _window_constraints(x, groups, windows):
    """The constraints "at most one chosen item per window of groups" (``z == G @ x``,
    ``W @ z <= 1``; without ``groups`` the windows are over ``x``), with the model's added
    rows, variables and nonzeros.  Wide windows over many groups are written over the
    running sums of ``z`` (:func:`camplace.optimise.separation.window_runs`): the same
    relaxation in a fraction of the nonzeros."""
    import cvxpy as cp

    w = sparse.csr_matrix(windows)
    if sep.use_runs(w):
        runs = sep.window_runs(w)
        n_g = w.shape[1]
        p = cp.Variable(n_g)
        link = x if groups is None else sparse.csr_matrix(groups) @ x
        steps = sep.running_sums(n_g)
        nnz = runs.nnz + steps.nnz + (n_g if groups is None else groups.nnz)
        return [steps @ p == link, runs @ p <= 1], n_g + w.shape[0], n_g, nnz
    if groups is None:
        return [w @ x <= 1], w.shape[0], 0, w.nnz
    z = cp.Variable(groups.shape[0])
    return [z == sparse.csr_matrix(groups) @ x, w @ z <= 1], groups.shape[0] + w.shape[0], groups.shape[0], groups.nnz + w.nnz


#: How often [s] the waiting thread looks up from a MILP solve (for Ctrl-C and SIGTERM).
_POLL_S = 0.1

#: Seconds a solve may run past its time limit before it is abandoned (a solver's own
#: limit is checked between its steps, and one step of a big model can take seconds).
GRACE_S = 0.5

_verbose = False


@contextlib.contextmanager
def solver_output(verbose: bool = True):
    """Within the block the MILP solvers print their logs (``verbose=True``) or nothing
    at all (the default everywhere: camplace's own lines only on stdout and stderr)."""
    global _verbose
    old, _verbose = _verbose, bool(verbose)
    try:
        yield
    finally:
        _verbose = old


def solvers_verbose() -> bool:
    """Whether the solvers may print (:func:`solver_output`)."""
    return _verbose


@contextlib.contextmanager
def _quiet():
    """File descriptors 1 and 2 on the null device, unless the solvers may print: HiGHS
    writes some lines from C whatever its options say (its banner, a line of the MIP
    solver), which no Python-level redirection catches."""
    if _verbose:
        yield
        return
    saved = []
    try:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (AttributeError, ValueError, OSError):
                pass
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in (1, 2):
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
        finally:
            os.close(devnull)
    except OSError:  # no such descriptor (an embedding without a console): nothing to hide
        pass
    try:
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


#: The name of the threads MILP solves run on.
SOLVER_THREAD = "camplace-milp"


_left_behind = False


def solves_left() -> bool:
    """Whether a MILP solve was left on its thread (interrupted by a signal or abandoned
    past its time limit): the solver's own threads may still be at work, or in a state
    that aborts the interpreter's exit (HiGHS: "terminate called without an active
    exception"), even once the thread is done."""
    return _left_behind or any(t.name == SOLVER_THREAD and t.is_alive() for t in threading.enumerate())


def _block_signals() -> None:
    # SIGINT and SIGTERM go to the main thread (which turns them into KeyboardInterrupt),
    # never to this one or the solver's worker threads it starts (they inherit the mask):
    # a signal landing in a HiGHS worker aborted the process ("terminate called without
    # an active exception", exit -6 in place of 143)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


class _Abandoned(Exception):
    """The solve ran :data:`GRACE_S` past its time limit and was left to finish alone."""


def _interruptibly(run, time_limit: float | None = None):
    """``run()`` on a daemon thread, its result returned here; stoppable at once by
    Ctrl-C and SIGTERM, and abandoned (:class:`_Abandoned`) :data:`GRACE_S` after
    ``time_limit`` [s].

    A solver's C code does not return to Python until it is done, so a signal would wait
    for it (for the whole time limit).  The solve runs on a daemon thread instead (HiGHS
    releases the GIL while it works) and this thread waits in short steps, where Python
    delivers the signal: the ``KeyboardInterrupt`` propagates at once, and the abandoned
    solve ends with the process (or at its own time limit).  The solver's exceptions are
    raised here.  File descriptors 1 and 2 are on the null device meanwhile (:func:`_quiet`).
    """
    box: dict = {}

    def work():
        _block_signals()
        try:
            box["value"] = run()
        except BaseException as exc:  # handed to the waiting thread
            box["error"] = exc

    global _left_behind
    give_up = None if time_limit is None else time.perf_counter() + _seconds(time_limit) + GRACE_S
    with _quiet():
        worker = threading.Thread(target=work, name=SOLVER_THREAD, daemon=True)
        worker.start()
        try:
            while worker.is_alive():
                worker.join(_POLL_S)
                if give_up is not None and worker.is_alive() and time.perf_counter() > give_up:
                    raise _Abandoned()
        except BaseException:
            _left_behind = _left_behind or worker.is_alive()
            raise
    if "error" in box:
        raise box["error"]
    return box.get("value")


def solve_interruptibly(problem, **options) -> None:
    """``problem.solve(**options)``, stoppable at once by Ctrl-C and SIGTERM, silent
    unless :func:`solver_output` says otherwise, and abandoned (:class:`_Abandoned`) if it
    runs :data:`GRACE_S` past the time limit in ``options`` (HiGHS's ``time_limit``)."""
    if _verbose:
        options["verbose"] = True

    def run():
        # cvxpy warns "Solution may be inaccurate" after a time limit (the status says
        # it), on this thread, also after the caller stopped waiting for it
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            problem.solve(**options)

    _interruptibly(run, options.get("time_limit"))


def _solver_options(solver: str, time_limit: float | None) -> dict:
    """The keyword arguments of ``problem.solve`` for ``solver``: its defaults and the
    time limit [s] in its own option name (HiGHS's banner silenced)."""
    options = {}
    for key, value in _DEFAULT_OPTIONS.get(solver, {}).items():
        options[key] = dict(value) if isinstance(value, dict) else value
    if time_limit is not None:
        for key, value in _TIME_LIMIT_OPTION[solver](_seconds(time_limit)).items():
            if isinstance(value, dict):
                options.setdefault(key, {}).update(value)
            else:
                options[key] = value
    if solver == "HIGHS":
        _silence_highs_banner()
    return options


def _chosen_items(x, n: int, k: int, status, extra, solver: str) -> np.ndarray | None:
    """The indices of the ``k`` items the solution sets to 1, or None when the solver
    left no integral, feasible point with exactly ``k`` of them (a time limit hit before
    HiGHS found one, an inaccurate relaxation value)."""
    import cvxpy as cp

    if x.value is None or status not in cp.settings.SOLUTION_PRESENT:
        return None
    if solver == "HIGHS" and extra is not None and getattr(extra, "primal_solution_status", 2) != 2:
        return None  # no feasible point (the time ran out first)
    xv = np.asarray(x.value, dtype=float).ravel()
    if xv.shape != (n,) or not np.all(np.isfinite(xv)):
        return None
    pick = np.flatnonzero(xv > 0.5)
    return pick if len(pick) == k and np.all(np.abs(xv - np.round(xv)) < 1e-3) else None


def _seconds(time_limit: float) -> float:
    """A solver's time limit [s]: at least 1 ms (a limit of 0 means 'none' to some)."""
    return max(float(time_limit), 1e-3)


@dataclass(frozen=True)
class HighsResult:
    """Outcome of :func:`solve_highs`: ``x`` the solution (None without one), ``objective``
    its value (NaN without one), ``status`` scipy's code (0: optimal, 1: a limit hit),
    ``bound`` HiGHS's dual bound (-inf when it reports none)."""

    x: np.ndarray | None
    objective: float
    status: int
    bound: float


def solve_highs(
    cost: np.ndarray,
    integrality: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    matrix: sparse.spmatrix,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    *,
    rel_gap: float = 1e-7,
    time_limit: float | None = None,
) -> HighsResult:
    """Minimise ``cost @ x`` subject to ``row_lower <= matrix @ x <= row_upper`` and
    ``lower <= x <= upper``, ``x`` integral where ``integrality`` is 1: HiGHS through
    :func:`scipy.optimize.milp`, to the relative gap ``rel_gap``, silent (unless
    :func:`solver_output`), stoppable by a signal and abandoned past its time limit as
    :func:`solve_interruptibly` is."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    options = {"mip_rel_gap": rel_gap, "disp": _verbose}
    if time_limit is not None:
        options["time_limit"] = _seconds(time_limit)
    try:
        res = _interruptibly(
            lambda: milp(
                cost,
                integrality=integrality,
                bounds=Bounds(lower, upper),
                constraints=LinearConstraint(matrix, row_lower, row_upper),
                options=options,
            ),
            time_limit,
        )
    except _Abandoned:
        return HighsResult(None, np.nan, 1, -np.inf)
    bound = getattr(res, "mip_dual_bound", None)
    bound = float(bound) if bound is not None and np.isfinite(bound) else -np.inf
    objective = float(res.fun) if res.x is not None and res.fun is not None else np.nan
    return HighsResult(None if res.x is None else np.asarray(res.x), objective, int(res.status), bound)
