"""IPOPT through ``casadi.nlpsol``, as both optimal co-activation problems use it: options,
the per-iteration progress callback, the solve and its status."""
from __future__ import annotations

import sys
import time
from collections.abc import Mapping

import numpy as np

from kneestab._progress import ProgressFn, print_progress, report
from kneestab.errors import InputError

#: IPOPT output off unless ``options`` asks for it (``progress`` reports instead)
_IPOPT_QUIET = {"print_level": 0, "sb": "yes"}


#: IPOPT's own default of ``max_iter``, the ``total`` progress reports without one given
_MAX_ITER = 3000


def ipopt_options(options: Mapping | None) -> dict:
    """User IPOPT options as a dict, the ``ipopt.`` prefix optional; ``InputError`` if not a
    mapping."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise InputError(f"options must be a mapping of IPOPT options, got {options!r}")
    return {k[6:] if k.startswith("ipopt.") else k: v for k, v in options.items()}


def _iteration_callback(fn: ProgressFn, total: int, nx, ng, lbx, ubx, lbg, ubg):
    """A casadi.Callback for IPOPT's ``iteration_callback``: records ``(iteration, objective,
    infeasibility)`` in ``history`` and reports ``fn(iteration, total, message)`` once per
    iteration; infeasibility = largest violation of the bounds on x and g (unscaled). An
    exception in ``fn`` stops IPOPT and is re-raised afterwards."""
    import casadi as ca

    class _Callback(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.iteration, self.error, self.history = 0, None, []
            self.construct("kneestab_iteration", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity.dense(0)

        def eval(self, arg):
            x = np.asarray(arg[0]).ravel()
            g = np.asarray(arg[2]).ravel()
            viol = max(float(np.max(lbx - x, initial=0.0)), float(np.max(x - ubx, initial=0.0)),
                       float(np.max(lbg - g, initial=0.0)), float(np.max(g - ubg, initial=0.0)))
            objective = float(arg[1])
            self.history.append((self.iteration, objective, viol))
            try:
                report(fn, self.iteration, total, f"IPOPT iteration {self.iteration}: J = "
                       f"{objective:.6g} s, infeasibility {viol:.2g}", level=10)
            except BaseException as exc:  # re-raised by solve
                self.error = exc
                return [1]
            self.iteration += 1
            return [0]

    return _Callback()


def solve(nlp: dict, x0, lbx, ubx, lbg, ubg, ipopt: dict, progress: ProgressFn | None,
          functions: dict | None = None, multipliers=None):
    """Run IPOPT; returns (x, f, stats, seconds, history, multipliers): ``history`` the
    (iteration, objective, infeasibility) of every iteration when ``progress`` is given, else
    empty; ``multipliers`` (lam_g, lam_x) of the solution. Given, ``multipliers`` are IPOPT's
    initial ones (with its option ``warm_start_init_point``). ``functions``: nlpsol's own
    derivative functions (``jac_g``, ``hess_lag``) instead of those CasADi would derive from
    ``nlp``."""
    import casadi as ca
    nx, ng = nlp["x"].numel(), nlp["g"].numel()
    opts = {"print_time": False, "ipopt": {**_IPOPT_QUIET, **ipopt}, **(functions or {})}
    callback = None
    if progress is not None:
        total = int(ipopt.get("max_iter", _MAX_ITER))
        callback = _iteration_callback(progress, total, nx, ng, lbx, ubx, lbg, ubg)
        opts["iteration_callback"] = callback
    solver = ca.nlpsol("kneestab_optimal", "ipopt", nlp, opts)
    began = time.perf_counter()
    try:
        start = {} if multipliers is None else {"lam_g0": multipliers[0],
                                                 "lam_x0": multipliers[1]}
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **start)
    finally:
        if progress is print_progress:  # end its line, rewritten in place until here
            print(file=sys.stderr, flush=True)
    seconds = time.perf_counter() - began
    if callback is not None and callback.error is not None:
        raise callback.error
    history = tuple(callback.history) if callback is not None else ()
    lam = (np.asarray(sol["lam_g"]).ravel(), np.asarray(sol["lam_x"]).ravel())
    return np.asarray(sol["x"]).ravel(), float(sol["f"]), solver.stats(), seconds, history, lam


def solver_status(stats) -> tuple[bool, str, int]:
    """(success, IPOPT's return status, iterations) from the solver's stats."""
    return bool(stats.get("success", False)), str(stats.get("return_status", "unknown")), \
        int(stats.get("iter_count", -1))
