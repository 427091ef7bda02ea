"""The Floquet problem in collocation form: the periodic orbit and its monodromy matrix are
variables of the NLP, not a CVODES call inside every IPOPT evaluation.

Eq. 10 with its variational equation, ``y = (X, V, vec Phi)`` with ``y' = (f, vec(A Phi))``,
is collocated at the ``DEGREE`` Gauss-Legendre points of every interval of a mesh on the
cycle (order 2 DEGREE at the mesh points). The activations at those points are affine in the
knot values: the same B-splines through the samples that ``simulate`` integrates. The orbit
starts at ``(s, I)``; ``x(T) = s`` and the Jury conditions on ``Phi(T)`` are constraints on
the last mesh state. The collocation equations of Phi are the derivative of those of x, so
``Phi(T)`` is the exact monodromy matrix of the discretised motion.

The constraints are linear in the right-hand side at the points, ``g = G(x, F)`` with
``F_p = rhs(y_p)``, so their Jacobian ``G_x + G_F dF/dx`` and the Lagrangian's Hessian
``d2(lam_f f + lam . G)/dx2 + sum_p d2(mu_p . rhs)/dy_p2`` (``mu = G_F' lam``) are assembled
from the variant's compiled per-point Jacobian and Hessian (``<variant>_variational_*``): a
block per point, no colouring of the whole NLP. IPOPT uses the exact Hessian.

Where a muscle length crosses a corner of its force-length trapezoid (Eq. 8) A jumps, and
where V changes sign the force-velocity relation's second derivative does. An interval across
such a switch loses the method's order: with the sample intervals of the default bend |mu|
came out 0.5 % off CVODES (a jump), 6e-4 off with the jumps cut but not the sign changes of V.
So the mesh has a point at every switch: first where the trajectory switches, then
(``floquet.REMESH``) where the solution's own orbit does, each switch a root on the orbit's
collocation polynomials (``CollocationProblem.switch_times``), solved again from there
(``warm_start``, with the previous multipliers: ``carried``). With the knots fixed, Phi(T)
then equals CVODES's to about 1e-6 (tests/studies/test_collocation.py).

On one mesh the NLP holds the branches of the piecewise laws (the force-length segment, the
concentric or eccentric side, the kernels' guards) at the modes of its initial vector's points
(``derivations.dynamics.with_modes``): a point may not change branch between iterations, so
the NLP is smooth. Where the branches were chosen from the state, a point next to a corner
flipped across it from one iteration to the next and IPOPT cycled (MCR bi, 600 samples: the
infeasibility alternating between 1e-6 and 0.08). Each re-mesh takes the modes of the last
solution, whose switches its cuts are, so the final modes are the true ones.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from kneestab.dynamics import Activations, cvodes, equation_of_motion
from kneestab.dynamics.corners import MUSCLES, force_length_corners, has_trapezoid
from kneestab.kernels import variational_for

#: Gauss-Legendre points per mesh interval
DEGREE = 3
#: state size of the collocated system: x and vec Phi; and of a point's variables with the
#: activations (Ee, Ef)
STATE, POINT = 6, 8
#: the Jury conditions, the last constraints
JURY = 4
#: vec of the identity, Phi's start
_IDENTITY = cvodes.IDENTITY_2


def _lagrange(degree: int = DEGREE) -> tuple[np.ndarray, list]:
    """The nodes ``(0, tau_1, .., tau_d)`` of Gauss-Legendre collocation and the Lagrange
    polynomials ``l_r`` on them (``numpy.poly1d``)."""
    import casadi as ca
    nodes = np.r_[0.0, ca.collocation_points(degree, "legendre")]
    basis = []
    for r in range(degree + 1):
        poly = np.poly1d([1.0])
        for k in range(degree + 1):
            if k != r:
                poly *= np.poly1d([1.0, -nodes[k]]) / (nodes[r] - nodes[k])
        basis.append(poly)
    return nodes, basis


def legendre(degree: int = DEGREE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(tau, C, D)`` of Gauss-Legendre collocation: the points ``tau`` in (0, 1); with
    ``l_r`` the Lagrange polynomials on ``(0, tau_1, .., tau_d)``, ``C[r, j] = l_r'(tau_j)``
    (columns j = 1..d) and ``D[r] = l_r(1)``."""
    nodes, basis = _lagrange(degree)
    C = np.array([np.polyder(poly)(nodes) for poly in basis])
    D = np.array([poly(1.0) for poly in basis])
    return nodes[1:], C, D


def mesh(t: np.ndarray, dt: float, cuts=()) -> tuple[np.ndarray, np.ndarray]:
    """Starts and lengths of the mesh intervals: the sample intervals, each one holding one
    of the times ``cuts`` split there (a mesh point at each switch of the right-hand side)."""
    period = t.size * dt
    cuts = t[0] + np.mod(np.asarray(cuts, dtype=float) - t[0], period)
    if cuts.size:   # not within rounding of a sample time
        cuts = cuts[np.min(np.abs(cuts[:, None] - t[None, :]), axis=1) > 1e-9 * dt]
    starts = np.union1d(t, cuts)
    return starts, np.diff(np.r_[starts, t[0] + period])


def crossing_times(model, times: np.ndarray, X: np.ndarray, V: np.ndarray, *,
                   motion=None) -> np.ndarray:
    """Times at which a muscle length crosses a corner of its trapezoid, or V changes sign
    (the force-velocity relation's second derivative jumps), along a motion with ``X``, ``V``
    at the increasing ``times``: linear between them or, with ``motion(times) -> (X, V)``,
    its roots in the interval that brackets each (``scipy.optimize.elementwise.find_root``;
    linear interpolation alone is second order: a cut that far off a jump of A leaves an
    error of the jump times the offset in Phi)."""
    params = model.params
    corners = [(muscle, corner(params)) for muscle in MUSCLES
               if has_trapezoid(params, muscle) for _, corner in force_length_corners(muscle)]

    def distances(X_, V_):   # (switches, times): each one's distance from its switch
        zeros = np.zeros_like(X_)
        res = model.evaluate(X_, zeros, zeros)
        lengths = {"e": res.lme, "f": res.lmf}
        return np.array([np.asarray(V_, dtype=float)] +
                        [np.asarray(lengths[m], dtype=float) - c for m, c in corners])

    d = distances(X, V)
    which, i = np.nonzero(np.sign(d[:, :-1]) != np.sign(d[:, 1:]))
    if motion is None or not which.size:
        return np.sort(times[i] + (times[i + 1] - times[i]) * d[which, i] /
                       (d[which, i] - d[which, i + 1]))
    from scipy.optimize.elementwise import find_root

    def distance(time, switch):   # each root's own switch, at its trial times
        return distances(*motion(time))[switch, np.arange(time.size)]

    return np.sort(find_root(distance, (times[i], times[i + 1]), args=(which,)).x)


def _block_diagonal(blocks, local, offset: int, rows: int, columns: int):
    """The mapped per-point blocks (``local`` sparsity each, side by side) as one sparse
    matrix with block p at rows ``local.size1() * p`` (or ``offset + ...`` when square) and
    columns ``offset + local.size2() * p``. The nonzeros are already in the order of that
    matrix (column-major blocks, left to right), so this only reinterprets them."""
    import casadi as ca
    r, c = (np.array(a) for a in local.get_triplet())
    points = blocks.size2() // local.size2()
    p = np.repeat(np.arange(points), r.size)
    row_offset = offset if rows == columns else 0
    rr = row_offset + local.size1() * p + np.tile(r, points)
    cc = offset + local.size2() * p + np.tile(c, points)
    sp = ca.Sparsity.triplet(rows, columns, rr.tolist(), cc.tolist())
    return ca.sparsity_cast(blocks, sp)


@dataclass
class CollocationProblem:
    """The NLP in IPOPT's terms (``nlp``, bounds, ``options`` with the assembled Jacobian
    and Hessian), its layout and how to start and read it; ``x0`` the initial vector, whose
    collocation points fix the modes at which the NLP holds the branches of the piecewise
    laws."""
    samples: int
    knots: int
    intervals: int
    points: int
    mesh_starts: np.ndarray      # starts of the mesh intervals
    mesh_lengths: np.ndarray
    point_times: np.ndarray      # collocation points, interval by interval
    point_activations: tuple     # (b, Be, Bf): Ee = b + Be w, Ef = Bf w at the points
    nlp: dict | None = None
    options: dict | None = None
    lbx: np.ndarray | None = None
    ubx: np.ndarray | None = None
    lbg: np.ndarray | None = None
    ubg: np.ndarray | None = None
    x0: np.ndarray | None = None

    @property
    def mesh_times(self) -> np.ndarray:
        """The ends of the mesh intervals (the times of the mesh states M)."""
        return self.mesh_starts + self.mesh_lengths

    @property
    def _mesh_at(self) -> int:
        return self.knots + 2

    @property
    def _points_at(self) -> int:
        return self._mesh_at + STATE * self.intervals

    def path(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, X, V) of a solution vector: the orbit's start, the mesh points and the
        collocation points, in time order."""
        x = np.asarray(x, dtype=float).ravel()
        times = np.r_[self.mesh_starts[0], self.mesh_times, self.point_times]
        X = np.r_[x[self.knots], x[self._mesh_at:self._points_at:STATE],
                  x[self._points_at::POINT]]
        V = np.r_[x[self.knots + 1], x[self._mesh_at + 1:self._points_at:STATE],
                  x[self._points_at + 1::POINT]]
        order = np.argsort(times, kind="stable")
        return times[order], X[order], V[order]

    def unpack(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(knot values, orbit start, Phi(T)) of a solution vector."""
        x = np.asarray(x, dtype=float).ravel()
        K = self.knots
        last = x[self._mesh_at + STATE * (self.intervals - 1):self._points_at]
        return x[:K], x[K:K + 2], last[2:].reshape(2, 2, order="F")

    def switch_times(self, model, x) -> np.ndarray:
        """``crossing_times`` of a solution's orbit, the roots on its collocation
        polynomials."""
        return crossing_times(model, *self.path(x),
                              motion=lambda times: self.states_at(x, times)[:2])

    def carried(self, previous: CollocationProblem, multipliers
                ) -> tuple[np.ndarray, np.ndarray]:
        """IPOPT's initial (lam_g, lam_x) on this mesh from the ``multipliers`` of a solution
        of ``previous`` (another mesh of the cycle): those of the constraints both have (Ee
        at the samples, the Jury conditions, the knots' and the start's bounds) and, interval
        by interval, those of the previous interval that holds this one's midpoint (the same
        interval but where the cuts moved)."""
        lam_g, lam_x = (np.asarray(a, dtype=float).ravel() for a in multipliers)
        mid = self.mesh_starts + 0.5 * self.mesh_lengths
        old = np.clip(np.searchsorted(previous.mesh_starts, mid, side="right") - 1, 0,
                      previous.intervals - 1)
        g, x = np.zeros(self.lbg.size), np.zeros(self.lbx.size)
        n, kept = self.samples, self.knots + 2
        g[:n], g[-JURY:], x[:kept] = lam_g[:n], lam_g[-JURY:], lam_x[:kept]
        for new_rows, old_rows in zip(self._rows(np.arange(self.intervals)),
                                      previous._rows(old)):
            g[new_rows[0]], x[new_rows[1]] = lam_g[old_rows[0]], lam_x[old_rows[1]]
        return g, x

    def _rows(self, intervals: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(rows of g, entries of x) of each interval's own constraints and variables, in
        the same order for every mesh: its points' activations, collocation equations and
        variables, its continuity and its mesh state."""
        d, N = DEGREE, self.intervals
        collocation_at = self.samples + 2 * self.points
        continuity_at = collocation_at + d * STATE * N
        comp, two, eight = np.arange(STATE), np.arange(2), np.arange(POINT)
        out = []
        for i in intervals:
            pts = d * i + np.arange(d)
            rows = np.r_[(self.samples + 2 * pts[:, None] + two).ravel(),
                         (collocation_at + np.arange(d)[:, None] * STATE * N + STATE * i
                          + comp).ravel(),
                         continuity_at + STATE * i + comp]
            entries = np.r_[self._mesh_at + STATE * i + comp,
                            (self._points_at + POINT * pts[:, None] + eight).ravel()]
            out.append((rows, entries))
        return out

    def states_at(self, x, times) -> np.ndarray:
        """(STATE, len(times)) a solution's collocation polynomials (x and vec Phi) at
        ``times`` in [t0, t0 + period]: in each mesh interval the polynomial through the
        interval's start and its points."""
        x = np.asarray(x, dtype=float).ravel()
        times = np.asarray(times, dtype=float).ravel()
        d, N = DEGREE, self.intervals
        M = x[self._mesh_at:self._points_at].reshape(N, STATE).T
        Z = x[self._points_at:].reshape(-1, POINT).T[:STATE]
        begin = np.c_[np.r_[x[self.knots:self.knots + 2], _IDENTITY], M[:, :N - 1]]
        k = np.clip(np.searchsorted(self.mesh_starts, times, side="right") - 1, 0, N - 1)
        theta = (times - self.mesh_starts[k]) / self.mesh_lengths[k]
        values = [begin[:, k]] + [Z[:, d * k + r] for r in range(d)]   # at the nodes
        return sum(poly(theta) * value for poly, value in zip(_lagrange()[1], values))

    def _vector(self, w, s, states) -> np.ndarray:
        """The NLP vector of knot values ``w``, orbit start ``s`` and the ``states`` at the
        mesh ends and then the points; the activations at the points from ``w``."""
        b, Be, Bf = self.point_activations
        points = np.vstack([states[:, self.intervals:], b + Be @ w, Bf @ w])
        return np.r_[w, s, states[:, :self.intervals].ravel(order="F"),
                     points.ravel(order="F")]

    def start(self, model, cyc, P, w0) -> np.ndarray:
        """Initial NLP vector for knot values ``w0``: the motion from the trajectory's start
        with its Phi (one CVODES run), sampled at the mesh and the points."""
        import casadi as ca
        Ef = P @ w0
        act = Activations(cyc.t, np.clip(cyc.p + cyc.q * Ef, 0, 1), np.clip(Ef, 0, 1))
        x, time = ca.MX.sym("x", 2), ca.MX.sym("t")
        state, rhs, _, _ = cvodes.variational_system(
            equation_of_motion(model, x, time, act), x)
        times = np.r_[self.mesh_times, self.point_times]
        order = np.argsort(times, kind="stable")
        integ = cvodes.integrator("kneestab_collocation_start",
                                  {"x": state, "t": time, "ode": rhs}, cyc.t[0], times[order])
        try:
            path = np.array(integ(x0=np.r_[cyc.x0, _IDENTITY])["xf"])
        except RuntimeError:  # the start diverges: the trajectory with Phi = I
            path = None
        states = np.empty((STATE, times.size))
        if path is not None and np.isfinite(path).all():
            states[:, order] = path
        else:
            states[:2] = cyc.motion(times)
            states[2:] = np.array(_IDENTITY)[:, None]
        return self._vector(w0, cyc.x0, states)

    def warm_start(self, previous: CollocationProblem, x) -> np.ndarray:
        """Initial NLP vector from the solution ``x`` of ``previous`` (another mesh of the
        same cycle): its knots, start and collocation polynomials at this mesh's times."""
        x = np.asarray(x, dtype=float).ravel()
        states = previous.states_at(x, np.r_[self.mesh_times, self.point_times])
        return self._vector(x[:self.knots], x[self.knots:self.knots + 2], states)


def collocation_problem(cyc, P: np.ndarray, bound: float, reach: np.ndarray, initial, *,
                        functions: tuple | None = None, cuts=(), motion=None
                        ) -> CollocationProblem:
    """The Floquet NLP of ``floquet_optimum`` in collocation form on the cycle ``cyc`` with
    the knot matrix ``P``: least effort, ``0 <= Ee <= 1`` at the samples, the orbit start
    within ``reach`` of the trajectory's, x(T) = s, Jury conditions |det Phi| <= r^2 and
    |tr Phi| <= r + det Phi / r with r = ``bound``, on the mesh cut at ``cuts``.
    ``initial(layout) -> x0``: the initial vector on this mesh (``CollocationProblem.start``,
    ``warm_start``); the branches of the piecewise laws are held at its points' modes, or
    at those of ``motion(times) -> (X, V)`` (the motion whose switches are the ``cuts``).
    ``functions``: the per-point rhs, its Jacobian, Hessian and modes (default: the
    variant's, ``variational_for``)."""
    import casadi as ca
    model = cyc.model
    rhs_fn, jac_fn, hess_fn, modes_fn = functions or variational_for(model.variant)
    pv, dv = ca.DM(model.parameter_vector), ca.DM(model.derived_values)
    tau, C, D = legendre()
    d = tau.size
    starts, lengths = mesh(cyc.t, cyc.dt, cuts)
    N = starts.size
    n_pts = d * N
    point_times = (starts[:, None] + lengths[:, None] * tau[None, :]).ravel()
    basis = Activations(cyc.t, np.zeros(cyc.t.size), np.zeros(cyc.t.size)).basis_at(point_times)
    b, Be, Bf = basis @ cyc.p, basis @ (cyc.q[:, None] * P), basis @ P
    K = P.shape[1]
    layout = CollocationProblem(cyc.t.size, K, N, n_pts, starts, lengths, point_times, (b, Be, Bf))
    x0 = np.asarray(initial(layout), dtype=float)
    at_points = x0[layout._points_at:].reshape(n_pts, POINT).T.copy()
    if motion is not None:
        at_points[:2] = motion(point_times)
    held = ca.DM(modes_fn.map(n_pts)(at_points, pv, dv))

    w, s = ca.MX.sym("w", K), ca.MX.sym("s", 2)
    M, Y = ca.MX.sym("M", STATE, N), ca.MX.sym("Y", POINT, n_pts)
    x = ca.vertcat(w, s, ca.vec(M), ca.vec(Y))
    F = ca.MX.sym("F", STATE, n_pts)     # rhs at the points, a placeholder in G
    Z, U = Y[:STATE, :], Y[STATE:, :]
    begin = ca.horzcat(ca.vertcat(s, ca.DM(_IDENTITY)), M[:, :N - 1])
    point = [list(range(j, n_pts, d)) for j in range(d)]   # point j of every interval
    h = ca.repmat(ca.DM(lengths).T, STATE, 1)
    collocation = [F[:, point[j]] * h - C[0, j + 1] * begin -
                   sum(C[r + 1, j + 1] * Z[:, point[r]] for r in range(d)) for j in range(d)]
    continuity = M - D[0] * begin - sum(D[r + 1] * Z[:, point[r]] for r in range(d))
    sparse = lambda a: ca.sparsify(ca.DM(a))  # noqa: E731 (a point sees 2-3 knots)
    activations = ca.vec(U) - ca.vec(ca.horzcat(ca.DM(b) + ca.mtimes(sparse(Be), w),
                                                ca.mtimes(sparse(Bf), w)).T)
    ef = ca.mtimes(sparse(P), w)
    ee = ca.DM(cyc.p) + ca.DM(cyc.q) * ef
    phi = M[2:, N - 1]
    det, tr = phi[0] * phi[3] - phi[1] * phi[2], phi[0] + phi[3]
    r = bound
    equalities = ca.vertcat(activations, *[ca.vec(c) for c in collocation], ca.vec(continuity),
                            M[:2, N - 1] - s)
    G = ca.vertcat(ee, equalities, det, -det, tr - det / r, -tr - det / r)
    n_eq = equalities.numel()
    lbg = np.r_[np.zeros(cyc.t.size), np.zeros(n_eq), np.full(JURY, -np.inf)]
    ubg = np.r_[np.ones(cyc.t.size), np.zeros(n_eq), r * r, r * r, r, r]
    f = cyc.dt * (ca.sumsqr(ee) + ca.sumsqr(ef))

    # the rhs at the points and its derivatives, per point from the compiled kernels
    nx = x.numel()
    at = K + 2 + STATE * N      # where Y begins in x
    F_value = rhs_fn.map(n_pts)(Y, held, pv, dv)
    g = ca.substitute(G, F, F_value)
    G_x = ca.jacobian(G, x)                                   # F enters G linearly
    G_F = ca.DM(ca.Function("G_F", [x], [ca.jacobian(G, F)])(np.zeros(nx)))
    dF_dx = _block_diagonal(jac_fn.map(n_pts)(Y, held, pv, dv), jac_fn.sparsity_out(0), at,
                            STATE * n_pts, nx)
    jacobian = ca.substitute(G_x, F, F_value) + ca.mtimes(G_F, dF_dx)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", G.numel())
    mu = ca.reshape(ca.mtimes(G_F.T, lam_g), STATE, n_pts)
    outer = ca.substitute(lam_f * f + ca.dot(lam_g, G), F, ca.MX.zeros(STATE, n_pts))
    hessian = ca.triu(ca.hessian(outer, x)[0]) + _block_diagonal(
        hess_fn.map(n_pts)(Y, held, mu, pv, dv), hess_fn.sparsity_out(0), at, nx, nx)
    p = ca.MX.sym("p", 0)
    # no_nlp_grad, calc_lam_p off: nlpsol would differentiate the kernels' map itself
    options = {
        "no_nlp_grad": True, "calc_lam_p": False,
        "jac_g": ca.Function("kneestab_collocation_jac_g", [x, p], [g, jacobian],
                             ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("kneestab_collocation_hess_lag", [x, p, lam_f, lam_g],
                                [hessian], ["x", "p", "lam_f", "lam_g"],
                                ["triu_hess_gamma_x_x"])}

    # bounds: knots in [0, 1], the orbit's start near the trajectory's, X in the knee's range
    lo, hi = model.valid_range
    lbx, ubx = np.full(nx, -np.inf), np.full(nx, np.inf)
    lbx[:K], ubx[:K] = 0.0, 1.0
    lbx[K:K + 2], ubx[K:K + 2] = cyc.x0 - reach, cyc.x0 + reach
    lbx[K + 2:at:STATE], ubx[K + 2:at:STATE] = lo, hi
    lbx[at::POINT], ubx[at::POINT] = lo, hi
    return replace(layout, nlp={"x": x, "f": f, "g": g}, options=options, lbx=lbx, ubx=ubx,
                   lbg=lbg, ubg=ubg, x0=x0)
