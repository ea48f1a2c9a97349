#!/usr/bin/env python3
"""Reference optima of the *discrete* minimum-time problems, solved by an independent NLP solver.

This script documents how the numbers in ``discrete_optimum.toml`` (next to this file) were made.
It is not part of the Rust test suite and CI does not run it. It needs CasADi from PyPI
(``pip install casadi``; the Linux wheel bundles IPOPT with MUMPS), and scipy + mpmath for the
independent check of the double integrator (``--verify-di``).

The discrete problem (the one the crate's direct solver transcribes) is, for N uniform intervals:

    variables   X_k in R^n, U_k in R^m at the nodes k = 0..N, and the final time T;
    minimise    T
    subject to  X_{k+1} - X_k - (T/N)/2 * (f(X_k, U_k) + f(X_{k+1}, U_{k+1})) = 0,  k = 0..N-1,
                X_0 = the [initial] values,
                X_N[i] = the [final] values for the states listed in [final] (the others free),
                control bounds at every node k = 0..N,
                state bounds if the problem has [state_bounds] (none of the current ones has),
                T >= 1e-3 (a lower bound only).

The right-hand sides f are written out by hand below, one function per problem, from the
expanded equations printed by ``rigid-tmin analyze problems/NAME.toml`` (for the [mechanics]
problems: q' = a(q) p, p_k' = -1/2 da^{ij}/dq^k p_i p_j - dPi/dq^k + Q_k). Each function quotes
the printed equations it implements.

How the numbers are obtained:

1. IPOPT (through CasADi) with the exact Hessian, tol = 1e-12, tight acceptable and absolute
   tolerances, bound_relax_factor = 0 (IPOPT's default 1e-8 relaxes the bounds internally,
   so it would solve a slightly different problem), adaptive barrier update, a large
   iteration limit; from nine initial guesses (GUESSES: states on the straight line between
   the initial and the final values, T0 in {2, 4, 6}, constant controls at the middle of
   their box or half-way to a bound).
2. IPOPT's T is not good to 12 digits: an interior-point method stops at a barrier
   parameter mu ~ 1e-13, every active bound then sits ~mu/lambda inside its bound and T is
   too large by ~mu * (number of bounds), ~1e-11..1e-10 here; on manipulator3's singular
   arc the problem is so flat (reduced-Hessian eigenvalues down to ~1e-12) that IPOPT ends
   at its acceptable level with T wrong by up to ~1.6e-9. So its active set is taken and the
   KKT system of the problem with that active set (active controls fixed on their bounds,
   the other bounds dropped) is solved by Newton to rounding level (Case.kkt_newton,
   Case.polish), with a primal active-set correction should a freed control leave its box
   or a multiplier have the wrong sign. The result is a KKT point of the original discrete
   problem to ~1e-15 (checked: defects, stationarity, bounds, multiplier signs), and a
   second-order check (reduced Hessian) is made at the reported point.
3. The reported T is the smallest such KKT point; the other guesses must reach the same T
   (the spread between them is reported), worse KKT points found from some guesses are
   listed.

Usage:
    python3 discrete_optimum.py PROBLEM N [N ...] [--guesses T0:s,...]   # solve and print
    python3 discrete_optimum.py --all [--toml FILE]      # the full table (and write the TOML)
    python3 discrete_optimum.py --verify-di [N]          # double integrator, independent check
    python3 discrete_optimum.py --check-dynamics PATH/TO/rigid-tmin   # f vs `analyze`
    python3 discrete_optimum.py --explore-pendulum [N]   # other local optima of the pendulum

Versions used for discrete_optimum.toml: Python 3.11.7, CasADi 3.8.2 (IPOPT 3.14.19, MUMPS
5.8.2), numpy 2.4.6, scipy 1.17.1, mpmath 1.3.0.
"""

import argparse
import math
import sys
import time

import casadi as ca
import numpy as np

# --------------------------------------------------------------------------------------------
# The problems. Each entry gives: the state and control names (state order as in the crate: the
# coordinates then the momenta for [mechanics] files, the [dynamics] keys otherwise), the right-
# hand side f(x, u) (x, u are lists of CasADi expressions), the control bounds, the initial
# state, the fixed final states {index: value}, the state bounds (none here), and, for the
# initial guess, a guess of the free final states (the straight line goes from X_0 to it).
# --------------------------------------------------------------------------------------------


def f_double_integrator(x, u):
    # analyze: dx/dt = v ; dv/dt = u
    X, V = x
    (U,) = u
    return [V, U]


C2, C3, B3 = 6.0, 2.0, 1.0  # manipulator3 parameters


def f_manipulator3(x, u):
    # analyze (B3 = 1):
    #   dq1/dt = p1
    #   dq2/dt = p2/(1 + q1^2)
    #   dq3/dt = p3
    #   dp1/dt = u1 + q1*p2^2/(1 + q1^2)^2
    #   dp2/dt = u2
    #   dp3/dt = u3 - B3
    q1, q2, q3, p1, p2, p3 = x
    u1, u2, u3 = u
    d = 1 + q1**2
    return [p1, p2 / d, p3, u1 + q1 * p2**2 / d**2, u2, u3 - B3]


G_BRACH = 9.80665


def f_brachistochrone(x, u):
    # analyze (g = 9.80665):
    #   dx/dt = v*sin(theta) ; dy/dt = -v*cos(theta) ; dv/dt = g*cos(theta)
    X, Y, V = x
    (th,) = u
    return [V * ca.sin(th), -V * ca.cos(th), G_BRACH * ca.cos(th)]


I_ROT, C_ROT = 2.0, 1.0


def f_rigid_rotor(x, u):
    # analyze (I = 2): dq/dt = p/I ; dp/dt = u
    q, p = x
    (U,) = u
    return [p / I_ROT, U]


M_P, L_P, G_P = 1.0, 1.0, 1.0
UMAX_P = 0.5 * M_P * G_P * L_P


def f_pendulum(x, u):
    # analyze (m = l = g = 1): dq/dt = p/(m*l^2) ; dp/dt = u - m*l*g*sin(q)
    q, p = x
    (U,) = u
    return [p / (M_P * L_P**2), U - M_P * L_P * G_P * ca.sin(q)]


PROBLEMS = {
    "double_integrator": dict(
        states=["x", "v"], controls=["u"], f=f_double_integrator,
        u_min=[-1.0], u_max=[1.0],
        x0=[1.0, 1.0], xf={0: 0.0, 1: 0.0},
        free_final_guess={},
    ),
    "manipulator3": dict(
        states=["q1", "q2", "q3", "p1", "p2", "p3"], controls=["u1", "u2", "u3"],
        f=f_manipulator3,
        u_min=[-1.0, -C2, -C3], u_max=[1.0, C2, C3],
        x0=[1.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        xf={0: 2.0, 1: 0.363, 2: 1.0, 3: 0.0, 4: 0.0, 5: 0.0},
        free_final_guess={},
    ),
    "brachistochrone": dict(
        states=["x", "y", "v"], controls=["theta"], f=f_brachistochrone,
        u_min=[-math.pi / 2], u_max=[math.pi],
        x0=[0.0, 10.0, 0.0], xf={0: 10.0, 1: 5.0},
        # v(T) is free; the straight-line guess ends at the energy value sqrt(2 g (10 - 5)).
        # (With v = 0 everywhere, x' = v sin(theta) = 0 and the guess would be degenerate.)
        free_final_guess={2: math.sqrt(2 * G_BRACH * 5.0)},
    ),
    "rigid_rotor": dict(
        states=["q", "p"], controls=["u"], f=f_rigid_rotor,
        u_min=[-C_ROT], u_max=[C_ROT],
        x0=[0.0, 0.0], xf={0: math.pi / 2, 1: 0.0},
        free_final_guess={},
    ),
    "pendulum": dict(
        states=["q", "p"], controls=["u"], f=f_pendulum,
        u_min=[-UMAX_P], u_max=[UMAX_P],
        x0=[0.0, 0.0], xf={0: math.pi, 1: 0.0},
        free_final_guess={},
    ),
}

# Initial guesses: (label, T guess, control guess as a fraction s of the box, u = mid + s*half).
# s = 0 is the middle of the bounds (u = 0 for the symmetric boxes), s = +-1/2 half-way to a
# bound ("hi", "lo"). Nine guesses: T0 in {2, 4, 6} times s in {0, +1/2, -1/2}.
GUESSES = [(f"T{T0:g}/{name}", T0, s)
           for T0 in (2.0, 4.0, 6.0) for name, s in (("mid", 0.0), ("hi", 0.5), ("lo", -0.5))]

T_MIN = 1e-3

IPOPT_OPTIONS = {
    "tol": 1e-12,
    "acceptable_tol": 1e-10,
    "acceptable_constr_viol_tol": 1e-11,
    "acceptable_dual_inf_tol": 1e-9,
    "acceptable_compl_inf_tol": 1e-11,
    "constr_viol_tol": 1e-12,
    "dual_inf_tol": 1e-10,
    "compl_inf_tol": 1e-12,
    "bound_relax_factor": 0.0,
    "hessian_approximation": "exact",
    # The adaptive barrier update converges from more of the guesses than the monotone one
    # (which more often ends in IPOPT's restoration phase at a local minimiser of the
    # infeasibility, e.g. the double integrator's T = 1, u = -1). The barrier bias is removed
    # afterwards anyway (Case.polish), so the choice does not affect the reported T.
    "mu_strategy": "adaptive",
    "max_iter": 20000,
    "print_level": 0,
    "sb": "yes",
}


def build(problem, N):
    """The discrete NLP for `problem` with N intervals.

    The decision vector is w = [T, X_0, ..., X_N, U_0, ..., U_N]. Returns the CasADi NLP dict,
    the bounds lbw, ubw, lbg, ubg and index helpers.
    """
    P = PROBLEMS[problem]
    n, m = len(P["states"]), len(P["controls"])
    T = ca.SX.sym("T")
    X = [ca.SX.sym(f"X{k}", n) for k in range(N + 1)]
    U = [ca.SX.sym(f"U{k}", m) for k in range(N + 1)]
    F = [ca.vertcat(*P["f"]([X[k][i] for i in range(n)], [U[k][j] for j in range(m)]))
         for k in range(N + 1)]
    h = T / N
    # Trapezoidal defects, k = 0..N-1 (n each).
    g = [X[k + 1] - X[k] - h / 2 * (F[k] + F[k + 1]) for k in range(N)]
    w = ca.vertcat(T, *X, *U)
    nlp = {"x": w, "f": T, "g": ca.vertcat(*g)}

    inf = np.inf
    lbw = np.full(w.shape[0], -inf)
    ubw = np.full(w.shape[0], inf)
    lbw[0] = T_MIN  # T >= 1e-3, no upper bound

    def xi(k, i):  # index of X_k[i] in w
        return 1 + k * n + i

    def ui(k, j):  # index of U_k[j] in w
        return 1 + (N + 1) * n + k * m + j

    for i in range(n):  # X_0 fixed
        lbw[xi(0, i)] = ubw[xi(0, i)] = P["x0"][i]
    for i, val in P["xf"].items():  # fixed final states
        lbw[xi(N, i)] = ubw[xi(N, i)] = val
    for i, (lo, hi) in P.get("state_bounds", {}).items():  # none of the current problems
        for k in range(N + 1):
            if (k == 0) or (k == N and i in P["xf"]):
                continue
            lbw[xi(k, i)], ubw[xi(k, i)] = lo, hi
    for k in range(N + 1):  # control bounds at every node, k = 0 and k = N included
        for j in range(m):
            lbw[ui(k, j)], ubw[ui(k, j)] = P["u_min"][j], P["u_max"][j]
    lbg = np.zeros(n * N)
    ubg = np.zeros(n * N)
    return nlp, lbw, ubw, lbg, ubg, xi, ui, n, m


def initial_guess(problem, N, T_guess, s, xi, ui, size):
    """Straight line in the states from X_0 to the final values (fixed ones, or the guess of the
    free ones, default their initial value); constant controls u = mid + s*half-width."""
    P = PROBLEMS[problem]
    n, m = len(P["states"]), len(P["controls"])
    xend = list(P["x0"])
    for i, val in P["free_final_guess"].items():
        xend[i] = val
    for i, val in P["xf"].items():
        xend[i] = val
    w0 = np.zeros(size)
    w0[0] = T_guess
    for k in range(N + 1):
        t = k / N
        for i in range(n):
            w0[xi(k, i)] = (1 - t) * P["x0"][i] + t * xend[i]
        for j in range(m):
            mid = 0.5 * (P["u_min"][j] + P["u_max"][j])
            half = 0.5 * (P["u_max"][j] - P["u_min"][j])
            w0[ui(k, j)] = mid + s * half
    return w0


class Case:
    """The NLP of one (problem, N), built once, solved from several guesses."""

    def __init__(self, problem, N):
        self.problem, self.N = problem, N
        (self.nlp, self.lbw, self.ubw, self.lbg, self.ubg,
         self.xi, self.ui, self.n, self.m) = build(problem, N)
        opts = {"ipopt": IPOPT_OPTIONS, "print_time": False}
        self.solver = ca.nlpsol("solver", "ipopt", self.nlp, opts)
        # For our own, unscaled, KKT residuals at the returned point.
        w, g = self.nlp["x"], self.nlp["g"]
        lam_g = ca.SX.sym("lam_g", g.shape[0])
        lag = self.nlp["f"] + ca.dot(lam_g, g)
        self.g_fun = ca.Function("g", [w], [g])
        self.gradlag = ca.Function("gl", [w, lam_g], [ca.gradient(lag, w)])
        self.hess_fun = ca.Function("hl", [w, lam_g], [ca.hessian(lag, w)[0]])
        self.jac_fun = ca.Function("jg", [w], [ca.jacobian(g, w)])

    def _call(self, w0, lbw, ubw, lam_x0=None, lam_g0=None):
        args = dict(x0=w0, lbx=lbw, ubx=ubw, lbg=self.lbg, ubg=self.ubg)
        if lam_x0 is not None:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        sol = self.solver(**args)
        st = self.solver.stats()
        it = st.get("iterations", {})
        return dict(
            w=np.array(sol["x"]).ravel(), lam_x=np.array(sol["lam_x"]).ravel(),
            lam_g=np.array(sol["lam_g"]).ravel(), status=st["return_status"],
            iters=st["iter_count"],
            ipopt_inf_pr=it["inf_pr"][-1] if it else float("nan"),
            ipopt_inf_du=it["inf_du"][-1] if it else float("nan"))

    def residuals(self, w, lam_x, lam_g, lbw, ubw):
        """Own, unscaled KKT residuals of the ORIGINAL problem (bounds self.lbw, self.ubw) at
        (w, lam_x, lam_g); lbw, ubw are the bounds of the solve that produced them (to know
        which variables were fixed there). CasADi's convention: L = f + lam_g.g + lam_x.w,
        lam_x > 0 at an active upper bound, < 0 at an active lower bound.
          defect     max |trapezoidal defect|
          bound_viol max violation of the original bounds
          dual       max |dL/dw_i| over the variables not fixed in the original problem
          sign       max wrong-sign multiplier (|lam_x_i| of a bound that is not active, or
                     of the wrong side)
          compl_max  max |lam_x_i| * (distance of w_i to the bound lam_x_i points at)
          compl_sum  sum of the same: first-order estimate of the barrier's bias on T."""
        defect = float(np.max(np.abs(np.array(self.g_fun(w)).ravel())))
        bviol = float(max(np.max(self.lbw - w), np.max(w - self.ubw), 0.0))
        free = self.lbw < self.ubw
        r = np.array(self.gradlag(w, lam_g)).ravel() + lam_x
        dual = float(np.max(np.abs(r[free])))
        with np.errstate(invalid="ignore"):
            dist = np.where(lam_x > 0, self.ubw - w, w - self.lbw)
        cp = np.where(free & (lam_x != 0), np.abs(lam_x) * np.where(np.isfinite(dist), dist, 0.0), 0.0)
        # a multiplier pointing at an infinite bound is of the wrong sign outright
        wrong = free & (lam_x != 0) & ~np.isfinite(dist)
        sign = float(np.max(np.abs(lam_x[wrong]), initial=0.0))
        return dict(defect=defect, bound_viol=bviol, dual=dual, sign=sign,
                    compl_max=float(cp.max()), compl_sum=float(cp.sum()))

    def kkt_newton(self, w, lam_g, fixed, delta=1e-13, max_iter=100):
        """Newton's method on the KKT system of   min T  s.t.  defects = 0,  w_i fixed for i in
        `fixed`   (no inequalities). Unknowns: the non-fixed w and lam_g. Each step solves
            [ H + delta I   J^T ] [dw  ]     [ grad_w L ]
            [ J             0   ] [dlam] = - [ g        ]
        (sparse LU, SuperLU). H is singular along the directions in which the discrete
        optimum is not unique (the alternating control mode of the trapezoidal rule on arcs
        where a control is not at a bound, and the free control u3 of manipulator3's
        non-critical subsystem); the tiny proximal term delta I makes the matrix invertible
        and only damps the step along those directions, it does not move the fixed point.
        delta must be tiny: on manipulator3's singular arc the reduced Hessian has
        eigenvalues of 1e-10 and below in directions that do change T, and with delta = 1e-10
        Newton crawls (KKT residual stuck near 1e-11, T still wrong by ~1e-9 at N = 200);
        with delta = 1e-12..1e-14 it converges to rounding level in a few steps.
        Stops when the KKT residual no longer decreases (rounding level)."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla
        F = np.flatnonzero(~fixed)
        w = w.copy()
        lam = lam_g.copy()
        best = None
        history = []
        for it in range(max_iter + 1):
            gl = np.array(self.gradlag(w, lam)).ravel()[F]
            gv = np.array(self.g_fun(w)).ravel()
            res = max(np.max(np.abs(gl)), np.max(np.abs(gv)))
            history.append(res)
            if best is None or res < best[0]:
                best = (res, w.copy(), lam.copy(), it)
            # stop at rounding level: no progress by a factor 2 in 3 iterations
            if res < 5e-16 or (it >= 5 and min(history[-5:]) > 0.5 * min(history[:-5])):
                break
            if it == max_iter:
                break
            H = self.hess_fun(w, lam).sparse()[F][:, F]
            J = self.jac_fun(w).sparse()[:, F]
            K = sp.bmat([[H + delta * sp.identity(F.size), J.T], [J, None]], format="csc")
            d = spla.spsolve(K, -np.concatenate([gl, gv]))
            w[F] += d[:F.size]
            lam += d[F.size:]
        res, w, lam, it = best
        # lam_x of the fixed variables from stationarity: grad_w L + lam_x = 0.
        lam_x = -np.array(self.gradlag(w, lam)).ravel()
        lam_x[F] = 0.0
        return w, lam, lam_x, res, it

    def second_order(self, p):
        """Second-order check at a polished point p: the eigenvalues of the Hessian of the
        Lagrangian reduced to the null space of the defect Jacobian (w.r.t. the variables not
        fixed by the active set; all multipliers of the active bounds are nonzero here, so
        this is the critical cone). Returns (min eigenvalue, number of eigenvalues below
        1e-15 in magnitude, smallest eigenvalue above 1e-15, dimension). Eigenvalues ~ 0
        (rounding level, ~1e-18) are exact directions of non-uniqueness of the discrete
        optimum (manipulator3: the control u3 of the non-critical subsystem); tiny positive
        ones mean a weakly determined optimum (manipulator3's singular arc)."""
        import scipy.linalg as sla
        fixed = ~(self.lbw < self.ubw) | (p["lam_x"] != 0.0)
        F = np.flatnonzero(~fixed)
        H = np.array(self.hess_fun(p["w"], p["lam_g"]))[np.ix_(F, F)]
        J = np.array(self.jac_fun(p["w"]))[:, F]
        Z = sla.null_space(J)
        if Z.shape[1] == 0:
            return float("inf"), 0, float("inf"), 0
        ev = np.linalg.eigvalsh(Z.T @ H @ Z)
        pos = ev[ev > 1e-15]
        return (float(ev.min()), int(np.sum(np.abs(ev) <= 1e-15)),
                float(pos.min()) if pos.size else float("inf"), int(ev.size))

    def polish(self, r, max_rounds=30, act_tol=1e-4, sign_tol=1e-12, bound_tol=1e-13):
        """Remove the barrier bias of an interior-point solution.

        IPOPT stops at a barrier parameter mu ~ 1e-13, so each active bound sits about
        s_i = mu/lam_i inside its bound and T is too large by about sum(lam_i s_i) ~ mu * (number
        of bounds): ~1e-11..1e-10 here, visible in the 11th digit (and the solves from
        different guesses then differ at that level). Here the active set is read off the
        IPOPT solution, the active variables are fixed ON their bounds, all other bounds are
        dropped, and the KKT system of the resulting equality-constrained problem is solved by
        Newton (kkt_newton), from the IPOPT point.

        Activity: a bound is taken as active where w_i is within act_tol (relative to the
        width of the box) of it and the multiplier points at it. On the central path
        lam_i s_i ~ mu for every bound, so act_tol = 1e-4 means lam_i > ~1e4 mu: a clearly
        active bound. (1e-6 is too tight: at manipulator3's junctions u2 sits on its bound
        with a multiplier of only ~2e-7, i.e. ~3e-6 inside it.)

        Then a primal active-set correction, one bound at a time: if the Newton point leaves
        the box, go from the current (feasible) point towards it only up to the first bound
        met and add that bound; else if a fixed variable's multiplier has the wrong sign
        (beyond sign_tol), release the worst one. The result is accepted as a KKT point of
        the original discrete problem when neither happens."""
        w, lam_x = r["w"], r["lam_x"]
        free0 = self.lbw < self.ubw
        width = np.where(np.isfinite(self.ubw - self.lbw), self.ubw - self.lbw, 1.0)
        at_up = free0 & (self.ubw - w < act_tol * width) & (lam_x > 0)
        at_lo = free0 & (w - self.lbw < act_tol * width) & (lam_x < 0)
        lam_g = r["lam_g"]
        w = np.clip(w, self.lbw, self.ubw)
        changes = []
        for rnd in range(1, max_rounds + 1):
            w0 = np.where(at_up, self.ubw, np.where(at_lo, self.lbw, w))
            fixed = ~free0 | at_up | at_lo
            pw, pg, pl, kkt, nit = self.kkt_newton(w0, lam_g, fixed)
            over_up = free0 & ~fixed & (pw > self.ubw + bound_tol)
            over_lo = free0 & ~fixed & (pw < self.lbw - bound_tol)
            bad_up = at_up & (pl < -sign_tol)  # fixed at the upper bound, multiplier pulls down
            bad_lo = at_lo & (pl > sign_tol)
            if over_up.any() or over_lo.any():
                # step length to each violated bound along w0 -> pw; take the first one met
                d = pw - w0
                with np.errstate(divide="ignore", invalid="ignore"):
                    a = np.where(over_up, (self.ubw - w0) / d,
                                 np.where(over_lo, (self.lbw - w0) / d, np.inf))
                i = int(np.argmin(a))
                alpha = float(np.clip(a[i], 0.0, 1.0))
                w = w0 + alpha * d
                lam_g = pg
                if over_up[i]:
                    at_up[i] = True
                else:
                    at_lo[i] = True
                changes.append(f"+{i}")
                continue
            if bad_up.any() or bad_lo.any():
                i = int(np.argmax(np.where(bad_up | bad_lo, np.abs(pl), 0.0)))
                at_up[i] = at_lo[i] = False
                w, lam_g = pw, pg
                changes.append(f"-{i}")
                continue
            break
        pw = np.clip(pw, self.lbw, self.ubw)  # moves nothing by more than bound_tol
        res = self.residuals(pw, pl, pg, self.lbw, self.ubw)
        weak = int(((at_up & (pl < 0)) | (at_lo & (pl > 0))).sum())
        ok = (kkt < 1e-12 and not (over_up.any() or over_lo.any() or bad_up.any()
                                   or bad_lo.any()))
        return dict(T=pw[0], kkt=kkt, iters=nit, rounds=rnd, changes=changes,
                    n_active=int(at_up.sum() + at_lo.sum()), n_weak=weak,
                    w=pw, lam_x=pl, lam_g=pg, ok=ok, **res)

    def solve(self, T_guess, s):
        w0 = initial_guess(self.problem, self.N, T_guess, s, self.xi, self.ui, self.lbw.size)
        t0 = time.time()
        r = self._call(w0, self.lbw, self.ubw)
        r.update(self.residuals(r["w"], r["lam_x"], r["lam_g"], self.lbw, self.ubw))
        r["T_ipopt"] = r["w"][0]
        r["success"] = (r["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                        and r["defect"] < 1e-10 and r["bound_viol"] < 1e-10 and r["dual"] < 1e-8)
        r["polished"] = self.polish(r) if r["success"] else None
        r["T"] = r["polished"]["T"] if r["success"] else r["T_ipopt"]
        r["time"] = time.time() - t0
        return r

    def controls(self, w):
        """U as an (N+1) x m array."""
        return np.array([[w[self.ui(k, j)] for j in range(self.m)] for k in range(self.N + 1)])


def converged(r):
    """Accepted: IPOPT converged (own unscaled residuals small) and the polished point is a KKT
    point of the original problem to rounding."""
    p = r["polished"]
    return r["success"] and p["ok"] and p["defect"] < 1e-12 and p["dual"] < 1e-12


def run_case(problem, N, guesses=None, verbose=True):
    case = Case(problem, N)
    results = []
    for label, Tg, s in guesses or GUESSES:
        r = case.solve(Tg, s)
        r["guess"] = (label, Tg, s)
        results.append(r)
        if verbose:
            line = (f"  {problem:18s} N={N:4d} guess {label} (T0={Tg:g}, s={s:+g}): "
                    f"IPOPT T = {r['T_ipopt']:.16g} {r['status']} {r['iters']} it, "
                    f"inf_pr {r['ipopt_inf_pr']:.1e} inf_du {r['ipopt_inf_du']:.1e}; own defect "
                    f"{r['defect']:.1e} dual {r['dual']:.1e} sum(lam*s) {r['compl_sum']:.1e}")
            p = r["polished"]
            if p is not None:
                line += (f"\n      polished T = {p['T']:.16g} ({'ok' if p['ok'] else 'NOT OK'}, "
                         f"Newton {p['iters']} it, KKT residual {p['kkt']:.1e}, "
                         f"{p['rounds']} round(s) {' '.join(p['changes'])}, {p['n_active']} active bounds "
                         f"({p['n_weak']} weak); defect {p['defect']:.1e} dual "
                         f"{p['dual']:.1e}; T_ipopt - T = {r['T_ipopt'] - p['T']:.1e})")
            print(line + f"  [{r['time']:.1f} s]", flush=True)
    return case, results


def agreement_digits(values):
    """Number of significant digits on which the values agree: -log10(spread/|mean|)."""
    v = np.array(values)
    spread = float(v.max() - v.min())
    if spread == 0.0:
        return spread, 16.0
    return spread, -math.log10(spread / abs(v.mean()))


# --------------------------------------------------------------------------------------------
# The full table and the TOML file.
# --------------------------------------------------------------------------------------------

TABLE = {
    "double_integrator": [10, 20, 50, 100, 200, 400],
    "manipulator3": [25, 50, 100, 200, 400],
    "brachistochrone": [50, 100, 200],
    "rigid_rotor": [50, 100, 200],
    "pendulum": [50, 100, 200],
}


def solver_string():
    return (f"IPOPT {IPOPT_VERSION} (MUMPS {MUMPS_VERSION}) via CasADi {ca.__version__}, "
            f"tol 1e-12, bound_relax_factor 0, exact Hessian; then Newton on the KKT system "
            f"with IPOPT's active set, to rounding level")


# Bundled with the casadi 3.8.2 wheel (printed in IPOPT's banner: "This is Ipopt version
# 3.14.19, running with linear solver MUMPS 5.8.2."). Checked at run time by ipopt_banner().
IPOPT_VERSION = "3.14.19"
MUMPS_VERSION = "5.8.2"


def ipopt_banner():
    """IPOPT's own version line, captured from a tiny solve (IPOPT writes to the C stdout)."""
    import os
    import tempfile
    x = ca.SX.sym("x")
    s = ca.nlpsol("s", "ipopt", {"x": x, "f": (x - 1) ** 2},
                  {"ipopt": {"print_level": 5}, "print_time": False})
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+") as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            s(x0=0)
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        for line in tmp:
            if line.startswith("This is Ipopt version"):
                return line.strip()
    return "unknown"


def summarise(case, results):
    """Group the converged solves of one case by their T (distinct local optima differ by far
    more than 1e-9), check the second-order conditions at the best one."""
    ok = sorted((r for r in results if converged(r)), key=lambda r: r["T"])
    groups = []
    for r in ok:
        if groups and abs(r["T"] - groups[-1][0]["T"]) < 1e-9:
            groups[-1].append(r)
        else:
            groups.append([r])
    s = dict(n_ok=len(ok), n=len(results), groups=groups)
    if groups:
        best = groups[0]
        s["T"] = float(best[0]["T"])
        s["spread"], s["digits"] = agreement_digits([r["T"] for r in best])
        s["ipopt_spread"], _ = agreement_digits([r["T_ipopt"] for r in best])
        s["bias"] = max(r["T_ipopt"] - r["T"] for r in best)
        s["kkt"] = max(r["polished"]["kkt"] for r in best)
        s["defect"] = max(r["polished"]["defect"] for r in best)
        s["dual"] = max(r["polished"]["dual"] for r in best)
        s["n_active"] = sorted({r["polished"]["n_active"] for r in best})
        s["n_weak"] = max(r["polished"]["n_weak"] for r in best)
        s["eig_min"], s["n_zero"], s["eig_pos"], s["dim"] = case.second_order(best[0]["polished"])
    return s


def why(r):
    """Why a solve was not accepted, in a few words."""
    if not r["success"]:
        return f"IPOPT {r['status']}, T = {r['T_ipopt']:.4g}"
    p = r["polished"]
    return f"IPOPT {r['status']} but KKT polish failed (residual {p['kkt']:.0e})"


def print_summary(problem, N, s):
    if not s["groups"]:
        print(f"  => {problem} N={N}: no converged solve", flush=True)
        return
    print(f"  => {problem} N={N}: T = {s['T']!r}, {len(s['groups'][0])}/{s['n']} guesses agree "
          f"(spread {s['spread']:.1e}, {s['digits']:.1f} digits; IPOPT alone: spread "
          f"{s['ipopt_spread']:.1e}, T_ipopt - T up to {s['bias']:.1e}); KKT residual "
          f"{s['kkt']:.1e}; reduced Hessian (dim {s['dim']}): min eigenvalue {s['eig_min']:.2e}, "
          f"{s['n_zero']} within 1e-15 of 0, smallest positive {s['eig_pos']:.2e}", flush=True)
    for g in s["groups"][1:]:
        print(f"     other converged point: T = {float(g[0]['T'])!r} from "
              f"{', '.join(r['guess'][0] for r in g)}", flush=True)
    failed = [r for r in s["all"] if not converged(r)]
    if failed:
        print("     not accepted: " + ", ".join(f"{r['guess'][0]} ({why(r)})" for r in failed))


def run_all(toml_path=None):
    banner = ipopt_banner()
    print(banner)
    print(f"CasADi {ca.__version__}")
    out = {}
    for problem, Ns in TABLE.items():
        out[problem] = []
        for N in Ns:
            case, results = run_case(problem, N)
            s = summarise(case, results)
            s["all"] = results
            print_summary(problem, N, s)
            out[problem].append((N, s))
    di_checks = []
    for N in (10, 20, 50):
        chk = verify_di(N)
        if chk is not None:
            T_ip, T_sq, T_nt = chk
            import mpmath as mp
            di_checks.append((N, mp.nstr(T_nt, 20), float(T_sq - T_nt), float(T_ip - T_nt)))
    if toml_path:
        write_toml(toml_path, out, banner, di_checks)
    return out


NOTES = {
    "double_integrator": [
        "# From several guesses IPOPT ends with Infeasible_Problem_Detected at T = 1: its",
        "# restoration phase stops at a local minimiser of the infeasibility, u = -1 everywhere",
        "# and T = 1 (v_N = 1 - T, x_N = 1 + T - T^2/2: |c|^2 is stationary in T there). These",
        "# solves are discarded; at least 3 of the 9 guesses converge for every N.",
    ],
    "manipulator3": [
        "# The eigenvalues ~0 of the reduced Hessian (N - 1 of them) are the directions of u3:",
        "# the {q3, p3} subsystem is not critical, so u3 is not unique. The smallest positive one",
        "# (falling like h^5) belongs to u2 on the singular arc, where the trapezoidal rule sees",
        "# only the sums u2_k + u2_(k+1): the alternating part of u2 is fixed by a curvature of",
        "# only 1e-7 (N = 25) .. 1e-13 (N = 400). IPOPT stops on that flat valley with T too large",
        "# by up to ~2e-9; T itself is well defined (all guesses give the same T after Newton).",
    ],
    "brachistochrone": [
        "# The worse KKT points are artefacts of the discretisation: one control node near the",
        "# end (k = N - 1) jumps to the bound theta = -pi/2.",
    ],
    "pendulum": [
        "# The pendulum has many other KKT points: more swings (at N = 100, T = 14.686, 17.527,",
        "# 20.255, 21.119, 23.562, with 3 to 5 switches) and spurious ones with T of several",
        "# hundred and u alternating +-umax from node to node. None was reached from the 9",
        "# straight-line guesses, and none below the T given here was found from 225 further",
        "# guesses q = pi t/T0 + A sin(k pi t/T0) (`--explore-pendulum 100`: 182 of the 200",
        "# converged ones end at this T, with the switch structure -umax, +umax, -umax).",
    ],
}


def write_toml(path, out, banner, di_checks=()):
    max_bias = max(s["bias"] for rows in out.values() for _, s in rows if s["groups"])
    lines = [
        "# Optimal final times T(N) of the DISCRETE minimum-time problems: trapezoidal collocation",
        "# on a uniform mesh of N intervals, states and controls at the nodes k = 0..N, control",
        "# bounds at every node, X_0 and the [final] states fixed, T >= 1e-3, minimise T. Solved",
        "# by an NLP solver independent of the crate. Made by tests/reference/discrete_optimum.py",
        "# (`python3 discrete_optimum.py --all --toml discrete_optimum.toml`), which states the",
        "# discrete problem exactly and writes out the dynamics of each problem by hand.",
        f"# {banner} CasADi {ca.__version__}.",
        "#",
        "# Method: IPOPT (tol 1e-12, exact Hessian, bound_relax_factor 0) from 9 initial guesses:",
        "# states on the straight line from X_0 to the final values, T0 in {2, 4, 6}, controls",
        "# constant at the middle of their box or half-way to the upper or lower bound. IPOPT",
        "# stops at a barrier parameter ~1e-13 and its T is then too large by ~1e-11..1e-10 (by",
        f"# up to {max_bias:.0e} for manipulator3, whose singular arc makes the problem very flat);",
        "# so its active set is taken and the KKT system of the problem with that active set is",
        "# solved by Newton to rounding level, and the result is checked to be a KKT point of the",
        "# original problem (freed controls within bounds, multipliers of the active bounds of",
        "# the right sign). The value given is the T of that point. The comments say how many",
        "# guesses reached it and the spread of T between them, IPOPT's statuses and iteration",
        "# counts, the KKT residual, and the eigenvalues of the reduced Hessian (second-order",
        "# check; 'dim 0' means that T is fixed by the defects and the active bounds alone).",
        "# All values are given to 17 digits; the guesses agree to within 1e-15.",
        "",
    ]
    if di_checks:
        lines[-1:-1] = [
            "# Independent check without IPOPT (`python3 discrete_optimum.py --verify-di N`): the",
            "# double integrator solved by scipy SLSQP (own start), and by Newton in 60-digit",
            "# arithmetic on the KKT system with SLSQP's active set (states eliminated exactly):",
        ] + [f"#   N = {N}: Newton T = {t_nt}, SLSQP - Newton = {dsq:.0e}, "
             f"table value - Newton = {dip:.0e}" for N, t_nt, dsq, dip in di_checks]
    for problem, rows in out.items():
        lines.append(f"[{problem}]")
        lines.append(f'solver = "{solver_string()}"')
        lines.extend(NOTES.get(problem, []))
        vals = []
        for N, s in rows:
            res = s["all"]
            its = [r["iters"] for r in res]
            stats = {}
            for r in res:
                stats[r["status"]] = stats.get(r["status"], 0) + 1
            stat = ", ".join(f"{v} {k}" for k, v in stats.items())
            if s["groups"]:
                lines.append(
                    f"# N = {N}: {len(s['groups'][0])}/{s['n']} guesses reach this T, spread "
                    f"{s['spread']:.0e}; IPOPT: {stat}, {min(its)}-{max(its)} iterations, "
                    f"T_ipopt - T <= {s['bias']:.0e}; KKT residual {s['kkt']:.0e}; "
                    f"{'/'.join(map(str, s['n_active']))} active bounds; reduced Hessian: "
                    + (f"dim {s['dim']}, min eigenvalue {s['eig_min']:.0e}, {s['n_zero']} ~ 0, "
                       f"smallest positive {s['eig_pos']:.0e}" if s["dim"] else "dim 0"))
                for g in s["groups"][1:]:
                    lines.append(f"#   also a worse KKT point T = {float(g[0]['T'])!r} from "
                                 f"{', '.join(r['guess'][0] for r in g)}")
                failed = [r for r in res if not converged(r)]
                if failed:
                    lines.append("#   not accepted: " + ", ".join(
                        f"{r['guess'][0]} ({why(r)})" for r in failed))
                vals.append(f'"{N}" = {s["T"]!r}')
            else:
                lines.append(f"# N = {N}: IPOPT: {stat}; no converged solve, no value")
        lines.append("final_time = { " + ", ".join(vals) + " }")
        lines.append("")
    with open(path, "w") as fh:
        fh.write("\n".join(lines))
    print(f"wrote {path}")


# --------------------------------------------------------------------------------------------
# Independent check of the double integrator (no IPOPT in these numbers):
#  1. scipy SLSQP on the same discrete NLP (same variables and constraints), from its own start;
#  2. Newton, in 60-digit arithmetic (mpmath), on the KKT system of the discrete problem with
#     the active set read off the SLSQP solution (which control nodes sit on u = -1 or +1).
#     For x' = v, v' = u the trapezoidal defects are explicit in X_{k+1},
#         v_{k+1} = v_k + h/2 (u_k + u_{k+1}),  x_{k+1} = x_k + h/2 (v_k + v_{k+1}),  h = T/N,
#     so the states are eliminated exactly, leaving the unknowns z = (T, the free u_k) and the
#     two terminal equations c(z) = (x_N, v_N) = 0. The KKT conditions of  min T s.t. c = 0
#     are  e_T + J^T mu = 0, c = 0; then the multipliers of the active bounds,
#     lambda_k = -dL/du_k, must point outwards (dL/du_k < 0 at u = +1, > 0 at u = -1). With
#     one free node the system is square (2 unknowns, 2 equations): the point is a vertex and,
#     with all those multipliers strictly of the right sign, a strict local minimiser.
# --------------------------------------------------------------------------------------------


def di_terminal(T, u, N, x0, v0):
    """(x_N, v_N) of the trapezoidal double integrator, exactly (works for floats and mpf)."""
    h = T / N
    x, v = x0, v0
    for k in range(N):
        vn = v + h / 2 * (u[k] + u[k + 1])
        x = x + h / 2 * (v + vn)
        v = vn
    return x, v


def verify_di(N=10):
    import mpmath as mp
    from scipy.optimize import minimize

    print(f"double_integrator N = {N}: independent checks")
    case, results = run_case("double_integrator", N, verbose=False)
    r = min((r for r in results if converged(r)), key=lambda r: r["T"])
    T_ip = float(r["T"])  # IPOPT + KKT polish, as in the table
    print(f"  IPOPT (+ polish): T = {T_ip!r}  (IPOPT alone {float(r['T_ipopt'])!r})")

    # 1. SLSQP on the full discrete NLP (variables T, X, U; the same constraints and bounds),
    #    states on the straight line; the first start that converges is used.
    J = ca.Function("J", [case.nlp["x"]], [ca.jacobian(case.nlp["g"], case.nlp["x"])])
    e_T = np.zeros(case.lbw.size)
    e_T[0] = 1.0
    bounds = [(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
              for lo, hi in zip(case.lbw, case.ubw)]
    for T0, s in [(3.5, 0.0), (4.0, -0.5), (3.0, -0.5), (6.0, 0.5), (5.0, -0.25)]:
        w0 = initial_guess("double_integrator", N, T0, s, case.xi, case.ui, case.lbw.size)
        res = minimize(lambda w: w[0], w0, jac=lambda w: e_T, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "eq",
                                     "fun": lambda w: np.array(case.g_fun(w)).ravel(),
                                     "jac": lambda w: np.array(J(w))}],
                       options={"ftol": 1e-15, "maxiter": 2000})
        defect = float(np.max(np.abs(np.array(case.g_fun(res.x)).ravel())))
        print(f"  SLSQP from T0 = {T0}, u = {s:+g}: T = {float(res.x[0])!r}  ({res.message}, "
              f"{res.nit} it, max defect {defect:.1e})")
        if res.success and defect < 1e-12:
            break
    else:
        print("  SLSQP did not converge from any start")
        return None
    T_sq = float(res.x[0])
    u_sq = case.controls(res.x)[:, 0]
    print("  SLSQP controls:", np.array2string(u_sq, precision=6, max_line_width=200))

    # 2. Newton on the KKT system of the reduced problem in 60-digit arithmetic.
    mp.mp.dps = 60
    one = mp.mpf(1)
    active = {k: (1 if u_sq[k] > 0 else -1) for k in range(N + 1)
              if abs(abs(u_sq[k]) - 1) < 1e-9}
    free = [k for k in range(N + 1) if k not in active]
    print(f"  active set (from SLSQP): u = -1 at {[k for k, s in active.items() if s < 0]}, "
          f"u = +1 at {[k for k, s in active.items() if s > 0]}, free {free}")
    nz = 1 + len(free)

    def controls_of(z):
        u = [mp.mpf(active.get(k, 0)) for k in range(N + 1)]
        for i, k in enumerate(free):
            u[k] = z[1 + i]
        return u

    def c(z):
        return mp.matrix(di_terminal(z[0], controls_of(z), N, one, one))

    def jac(fun, z, eps=mp.mpf(10) ** -25):
        """Central differences in 60 digits (error ~eps^2 = 1e-50 + rounding 1e-35)."""
        cols = []
        for i in range(len(z)):
            zp, zm = z.copy(), z.copy()
            zp[i] += eps
            zm[i] -= eps
            cols.append((fun(zp) - fun(zm)) / (2 * eps))
        Jm = mp.matrix(len(cols[0]), len(z))
        for i, col in enumerate(cols):
            for j in range(len(col)):
                Jm[j, i] = col[j]
        return Jm

    def kkt(y):  # y = (z, mu)
        z, mu = y[:nz], y[nz:]
        Jz = jac(c, z)
        st = Jz.T * mu
        st[0] += 1  # e_T
        out = mp.matrix(nz + 2, 1)
        for i in range(nz):
            out[i] = st[i]
        cz = c(z)
        out[nz], out[nz + 1] = cz[0], cz[1]
        return out

    y = mp.matrix([mp.mpf(T_sq)] + [mp.mpf(u_sq[k]) for k in free] + [0, 0])
    for it in range(30):
        F = kkt(y)
        if mp.norm(F) < mp.mpf(10) ** -30:
            break
        y += mp.lu_solve(jac(kkt, y, eps=mp.mpf(10) ** -15), -F)
    z, mu = y[:nz], y[nz:]
    T_nt = z[0]
    print(f"  Newton (mpmath, 60 digits): T = {mp.nstr(T_nt, 30)} after {it} iterations, "
          f"|KKT| = {mp.nstr(mp.norm(F), 3)}")
    # Multipliers of the active bounds: dL/du_k = mu . dc/du_k.
    u = controls_of(z)
    signs = []
    for k, s in active.items():
        def ck(t, k=k):
            uu = list(u)
            uu[k] = t[0]
            return mp.matrix(di_terminal(z[0], uu, N, one, one))
        dc = jac(ck, mp.matrix([u[k]]))
        dL = dc[0, 0] * mu[0] + dc[1, 0] * mu[1]
        signs.append((dL < 0) if s > 0 else (dL > 0))
        if k in (0, N) or k + 1 in free or k - 1 in free:
            print(f"    node {k}: u = {s:+d}, dL/du = {mp.nstr(dL, 8)}")
    print(f"  multipliers of all {len(active)} active bounds strictly of the right sign: "
          f"{all(signs)}; free u = {[mp.nstr(z[1 + i], 15) for i in range(len(free))]}, "
          f"mu = ({mp.nstr(mu[0], 12)}, {mp.nstr(mu[1], 12)})")
    print(f"  IPOPT+polish - Newton = {float(T_ip - T_nt):.2e}")
    print(f"  SLSQP        - Newton = {float(T_sq - T_nt):.2e}")
    print(f"  IPOPT alone  - Newton = {float(r['T_ipopt'] - T_nt):.2e}")
    return T_ip, T_sq, T_nt


# --------------------------------------------------------------------------------------------
# Search for other local optima of the pendulum: guesses that are not straight lines,
#   q(t) = pi s + A sin(k pi s),  p = dq/dt (m = l = 1),  s = t/T0,
# A in {-3, -1.5, 0, 1.5, 3}, k in {1, 2, 3}, T0 in {5, 8, 11, 15, 20}, u = 0 or +-umax/2.
# Prints the distinct KKT points found (T rounded to 9 digits) with how often each was hit.
# --------------------------------------------------------------------------------------------


def explore_pendulum(N=100):
    case = Case("pendulum", N)
    found, failed = {}, 0
    for T0 in (5, 8, 11, 15, 20):
        for A in (-3, -1.5, 0, 1.5, 3):
            for kf in (1, 2, 3):
                for s in (0.0, 0.5, -0.5):
                    w0 = initial_guess("pendulum", N, T0, s, case.xi, case.ui, case.lbw.size)
                    for k in range(N + 1):
                        t = k / N
                        w0[case.xi(k, 0)] = math.pi * t + A * math.sin(kf * math.pi * t)
                        w0[case.xi(k, 1)] = (math.pi + A * kf * math.pi
                                             * math.cos(kf * math.pi * t)) / T0
                    r = case._call(w0, case.lbw, case.ubw)
                    r.update(case.residuals(r["w"], r["lam_x"], r["lam_g"], case.lbw, case.ubw))
                    ok = (r["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                          and r["defect"] < 1e-10 and r["dual"] < 1e-8)
                    p = case.polish(r) if ok else None
                    if p is None or not p["ok"]:
                        failed += 1
                        continue
                    u = case.controls(p["w"])[:, 0]
                    switches = int(np.sum(np.diff(np.sign(u)) != 0))
                    key = round(float(p["T"]), 9)
                    found.setdefault(key, []).append((T0, A, kf, s, switches))
    print(f"pendulum N = {N}: {sum(len(v) for v in found.values())} KKT points from "
          f"{sum(len(v) for v in found.values()) + failed} guesses ({failed} not converged)")
    for T, hits in sorted(found.items()):
        print(f"  T = {T:.9f}: {len(hits):3d} guesses, u changes sign "
              f"{sorted({h[4] for h in hits})} times; e.g. (T0, A, k, s) = {hits[0][:4]}")
    return found


# --------------------------------------------------------------------------------------------
# Check of the hand-written right-hand sides against `rigid-tmin analyze`: the "Dynamics"
# block it prints (one `dX/dt = expr` line per state, in state order) is evaluated with the
# parameter values it prints, at random states and controls, and compared with f above; the
# control bounds it prints are compared with u_min, u_max. (The initial and final values
# were copied from the problem files by hand.)
# --------------------------------------------------------------------------------------------


def check_dynamics(binary, problems_dir, samples=20, seed=1):
    import re
    import subprocess
    rng = np.random.default_rng(seed)
    all_ok = True
    for name, P in PROBLEMS.items():
        out = subprocess.run([binary, "analyze", f"{problems_dir}/{name}.toml"],
                             capture_output=True, text=True, check=True).stdout
        params = {}
        m = re.search(r"^Parameters: (.*)$", out, re.M)
        if m:
            for item in m.group(1).split(", "):
                k, v = item.split(" = ")
                params[k] = float(v)
        block = out.split("## Dynamics")[1].split("```")[1]
        rhs = {}
        for line in block.strip().splitlines():
            lhs, expr = line.split(" = ", 1)
            rhs[lhs.strip()[1:-3]] = expr.replace("^", "**")  # "dq1/dt" -> "q1"
        assert list(rhs) == P["states"], (name, list(rhs), P["states"])
        # "Control bounds: -1 <= u1 <= 1, -6 <= u2 <= 6, ..." must match u_min, u_max
        cb = re.search(r"^Control bounds: (.*)$", out, re.M).group(1).split(", ")
        for j, item in enumerate(cb):
            lo, cname, hi = item.split(" <= ")
            assert cname == P["controls"][j], (name, cname)
            if float(lo) != P["u_min"][j] or float(hi) != P["u_max"][j]:
                print(f"  {name}: control bounds of {cname} differ from `analyze`: {item}")
                all_ok = False
        xs, us = ca.SX.sym("x", len(P["states"])), ca.SX.sym("u", len(P["controls"]))
        f = ca.Function("f", [xs, us], [ca.vertcat(*P["f"](
            [xs[i] for i in range(xs.shape[0])], [us[j] for j in range(us.shape[0])]))])
        env = {k: getattr(math, k) for k in ("sin", "cos", "tan", "exp", "log", "sqrt")}
        env.update(pi=math.pi, abs=abs, **params)
        err = 0.0
        for _ in range(samples):
            x = rng.uniform(-2, 2, len(P["states"]))
            u = rng.uniform(P["u_min"], P["u_max"])
            loc = dict(env, **dict(zip(P["states"], x)), **dict(zip(P["controls"], u)))
            ref = np.array([eval(rhs[s], {"__builtins__": {}}, loc) for s in P["states"]])
            mine = np.array(f(x, u)).ravel()
            err = max(err, float(np.max(np.abs(mine - ref) / (1 + np.abs(ref)))))
        ok = err < 1e-14
        all_ok &= ok
        print(f"  {name:18s} f vs `analyze`: max rel. difference {err:.1e} over {samples} "
              f"random points  {'OK' if ok else 'MISMATCH'}")
    return all_ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("problem", nargs="?", choices=sorted(PROBLEMS))
    ap.add_argument("N", nargs="*", type=int)
    ap.add_argument("--all", action="store_true", help="solve the whole table")
    ap.add_argument("--toml", help="with --all: write the results to this TOML file")
    ap.add_argument("--guesses", help="with PROBLEM: own guesses 'T0:s,T0:s,...' "
                    "(u = mid + s*half-width)")
    ap.add_argument("--verify-di", nargs="?", const=10, type=int, metavar="N",
                    help="independent check of the double integrator (default N = 10)")
    ap.add_argument("--check-dynamics", metavar="RIGID_TMIN",
                    help="compare the hand-written f with `RIGID_TMIN analyze problems/*.toml`")
    ap.add_argument("--explore-pendulum", nargs="?", const=100, type=int, metavar="N",
                    help="search for other local optima of the pendulum (default N = 100)")
    a = ap.parse_args()
    if a.explore_pendulum:
        explore_pendulum(a.explore_pendulum)
        return
    if a.check_dynamics:
        import os
        here = os.path.dirname(os.path.abspath(__file__))
        sys.exit(0 if check_dynamics(a.check_dynamics,
                                     os.path.join(here, "..", "..", "problems")) else 1)
    if a.verify_di:
        verify_di(a.verify_di)
    elif a.all:
        run_all(a.toml)
    elif a.problem:
        print(ipopt_banner())
        guesses = None
        if a.guesses:
            guesses = [(g, float(g.split(":")[0]), float(g.split(":")[1]))
                       for g in a.guesses.split(",")]
        for N in a.N or [100]:
            case, results = run_case(a.problem, N, guesses)
            s = summarise(case, results)
            s["all"] = results
            print_summary(a.problem, N, s)
    else:
        ap.print_help()


if __name__ == "__main__":
    main()
