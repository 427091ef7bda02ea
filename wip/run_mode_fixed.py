"""Prototype run: the Floquet NLP with mode-fixed kernels (wip/README.md)."""
import sys
import time

import numpy as np

import kneestab

sys.path.insert(0, "wip")
from mode_fixed import variational_with_modes

from kneestab.dynamics import ORBIT_OFFSET, cycle_floquet
from kneestab.kernels import artefacts
from kneestab.studies.optimal import collocation, floquet, problem

v, fl, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
m = kneestab.Model(v, fl); t, X, V, FG = kneestab.knee_bend(n)
cyc = problem.cycle_problem(m, t, X, V, FG); K = 20
P = floquet.knot_matrix(t.size, K)
lo, hi = cyc.eq1.interval(affine=True)
w0 = floquet._floquet_start(cyc, P, floquet.monodromy_function(cyc, P, 1e-8), 0.9, lo, hi)
rhs, jac, hess, modes_fn = variational_with_modes(artefacts().function(f"{v}_{fl}_dynamics"))
pv, dv = m.parameter_vector, m.derived_values
reach = 0.9 * ORBIT_OFFSET * cyc.excursion
def build(cuts, previous=None, xprev=None):
    """The problem on the mesh cut at ``cuts``, its start, modes from that start."""
    lay = collocation.collocation_problem(cyc, P, 0.9, reach, cuts=cuts)
    x0 = lay.start(m, cyc, P, w0) if previous is None else lay.warm_start(previous, xprev)
    Y = x0[lay._points_at:].reshape(-1, collocation.POINT).T
    md = np.array(modes_fn.map(Y.shape[1])(Y, pv, dv))
    prob = collocation.collocation_problem(cyc, P, 0.9, reach, cuts=cuts, functions=(rhs, jac, hess), modes=md)
    return prob, x0
cuts = collocation.crossing_times(m, cyc.t, cyc.res.X, cyc.res.V)
prob, x = build(cuts)
T0 = time.perf_counter()
for r in range(5):
    opts = {**floquet._FLOQUET_IPOPT, "max_iter": 150, **({"mu_init": 1e-4, "bound_push": 1e-8, "bound_frac": 1e-8} if r else {})}
    x, f, st, took, _ = floquet.solve(prob.nlp, np.clip(x, prob.lbx, prob.ubx), prob.lbx, prob.ubx, prob.lbg, prob.ubg, opts, None, prob.options)
    new = prob.switch_times(m, x)
    print(r, st["return_status"], st["iter_count"], f"J {f:.7f}", f"{took:.1f}s", "cut move", np.abs(new - cuts).max() if len(new) == len(cuts) else "count", flush=True)
    if len(new) == len(cuts) and np.abs(new - cuts).max() < 1e-4 * cyc.period and st["success"]:
        break
    cuts = new
    prob, x = build(cuts, prob, x)
w, orbit, phi = prob.unpack(x)
Ef = np.clip(P @ w, 0, 1)
ref = cycle_floquet(m, cyc.t, np.clip(cyc.p + cyc.q * Ef, 0, 1), Ef, cyc.x0, guess=orbit)
print("total %.1fs" % (time.perf_counter() - T0), "nlp", np.abs(np.linalg.eigvals(phi)).max(), "cvodes", ref.spectral_radius)
