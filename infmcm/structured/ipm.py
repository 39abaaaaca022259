"""A primal-dual interior-point method on the structured NLP (:mod:`infmcm.structured.blocks`).

IPOPT's algorithm in its main lines (Waechter and Biegler, Math. Program. 106, 2006):
the barrier problem min f - mu sum log(bounds' gaps) for a decreasing mu (the monotone
rule mu <- max(tol/10, min(0.2 mu, mu^1.5)) once the barrier error is below 10 mu),
Newton steps on its primal-dual equations with slacks for the inequalities, inertia
correction by a shift dw of the Hessian (first 1e-4, then x100 on a first correction and
x8 after), the fraction-to-the-boundary rule tau = max(0.99, 1 - mu), a filter line
search on (constraint violation, barrier function) with IPOPT's constants, and IPOPT's
scaled optimality error for the stopping test (``tol``, default 1e-8) with its
unscaled tolerances. Where the line search finds no acceptable step it takes IPOPT's
first resort, the soft restoration: the largest step that keeps the bounds, accepted
when it lowers the barrier problem's primal-dual error. What it leaves out:
second-order corrections, the feasibility restoration phase proper (a soft restoration
that makes no progress ends the solve with ``restoration needed``), NLP scaling.
IPOPT itself cannot take another linear solver through cyipopt, hence this loop: its
one expensive step, the linear system, is :class:`~infmcm.structured.kkt.SchurKKT`.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError
from .kkt import SchurKKT, SingularBlock

#: options the structured path takes in ``solve(options=...)``, with their defaults
IPM_OPTIONS = {
    "tol": 1e-8, "max_iter": 3000, "mu_init": 0.1, "constr_viol_tol": 1e-4,
    "dual_inf_tol": 1.0, "compl_inf_tol": 1e-4, "bound_push": 1e-8, "bound_frac": 1e-8,
    "bound_relax_factor": 1e-8, "honor_original_bounds": "yes", "simulate_start": "yes",
    "sample_threads": 1,
}
#: those of them IPOPT does not take
STRUCTURED_ONLY = ("simulate_start", "sample_threads")


def check_structured_values(options):
    """A ModelError for a bad value of an option only the structured path takes."""
    opts = options or {}
    if "simulate_start" in opts and opts["simulate_start"] not in ("yes", "no"):
        raise ModelError(f"option simulate_start = {opts['simulate_start']!r}: give 'yes' (each sample's "
                         "states solved from its dynamics at the start) or 'no'")
    n = opts.get("sample_threads", 1)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ModelError(f"option sample_threads = {n!r}: give a whole number of threads >= 1 (the samples "
                         "are split into that many groups, each evaluated and factorised on a thread)")


@dataclass
class IPMResult:
    """The end of an interior-point solve."""

    u: np.ndarray
    Y: np.ndarray
    status: str  #: "optimal", "max_iter", "restoration needed", "user stop", "error"
    message: str
    iterations: int
    objective: float
    factorisations: int = 0
    passes: int = 0
    soft_steps: int = 0  #: steps taken by the soft restoration
    seconds: dict = field(default_factory=dict)


def check_options(options):
    """The structured path's options from ``solve(options=...)``: IPOPT's names, a subset."""
    opts = dict(IPM_OPTIONS)
    for k, v in (options or {}).items():
        if k not in IPM_OPTIONS:
            raise ModelError(f"option {k!r} is not one the structured path takes ({', '.join(sorted(IPM_OPTIONS))}); "
                             "drop it or solve with linear_solver='default' (IPOPT)")
        opts[k] = v
    return opts


class _Layout:
    """Flat vector z = (u, Y, s0, sk) of the primal variables and slacks."""

    def __init__(self, b):
        self.b = b
        S = b.S
        self.sizes = [b.n_u, S * b.n_y, b.m0i, S * b.mki]
        self.cuts = np.cumsum([0] + self.sizes)

    def pack(self, u, Y, s0, sk):
        return np.concatenate([u, Y.ravel(), s0, sk.ravel()])

    def unpack(self, z):
        b, c = self.b, self.cuts
        return (z[c[0]:c[1]], z[c[1]:c[2]].reshape(b.S, b.n_y), z[c[2]:c[3]],
                z[c[3]:c[4]].reshape(b.S, b.mki))


def solve_ipm(b, opts, callback=None):
    """Solve the structured NLP ``b`` (SampleBlocks) from its start values; ``callback``
    is called each iteration as callback(it, f, inf_pr, inf_du, mu) and stops the solve
    by returning False."""
    t_start = _time.perf_counter()
    kkt = SchurKKT(b)
    L = _Layout(b)
    S = b.S
    tol = float(opts["tol"])
    u, Y = b.start()
    if opts["simulate_start"] == "yes":
        Y, _ = b.simulate(u, Y)
    c0e, d0, ce, dk = b.constraints(u, Y)
    zl = L.pack(b.u_lb, np.tile(b.y_lb, (S, 1)), b.d0_lb, np.tile(b.dk_lb, (S, 1)))
    zu = L.pack(b.u_ub, np.tile(b.y_ub, (S, 1)), b.d0_ub, np.tile(b.dk_ub, (S, 1)))
    zl_orig, zu_orig = zl.copy(), zu.copy()
    rf = float(opts["bound_relax_factor"])
    zl = np.where(np.isfinite(zl), zl - rf * np.maximum(1.0, np.abs(zl)), zl)
    zu = np.where(np.isfinite(zu), zu + rf * np.maximum(1.0, np.abs(zu)), zu)
    hasL, hasU = np.isfinite(zl), np.isfinite(zu)
    z = L.pack(u, Y, d0, dk)
    # push the start into the interior (IPOPT's bound_push and bound_frac)
    # variables by bound_push/bound_frac (default 1e-8: a simulated start stays on its
    # equations even for states of size 1e-5), slacks by IPOPT's 1e-2
    n_var = b.n_u + S * b.n_y
    k1 = np.where(np.arange(len(z)) < n_var, float(opts["bound_push"]), 1e-2)
    k2 = np.where(np.arange(len(z)) < n_var, float(opts["bound_frac"]), 1e-2)
    gap = np.where(hasL & hasU, zu - zl, np.inf)
    pL = np.minimum(k1 * np.maximum(1.0, np.abs(np.where(hasL, zl, 0.0))), k2 * gap)
    pU = np.minimum(k1 * np.maximum(1.0, np.abs(np.where(hasU, zu, 0.0))), k2 * gap)
    z = np.where(hasL, np.maximum(z, zl + pL), z)
    z = np.where(hasU, np.minimum(z, zu - pU), z)
    both = hasL & hasU & (zl + pL > zu - pU)
    z[both] = 0.5 * (zl[both] + zu[both])
    vL = np.where(hasL, 1.0, 0.0)
    vU = np.where(hasU, 1.0, 0.0)
    n_z = len(z)
    mE = b.m0e + S * b.n_y
    mI = b.m0i + S * b.mki
    l0e, lke = np.zeros(b.m0e), np.zeros((S, b.n_y))
    l0i, lki = np.zeros(b.m0i), np.zeros((S, b.mki))

    def evaluate(z):
        u, Y, s0, sk = L.unpack(z)
        f = b.objective(u)
        c0e, d0, ce, dk = b.constraints(u, Y)
        return f, (c0e, ce, d0 - s0, dk - sk)

    def theta_of(res):
        return float(sum(np.abs(r).sum() for r in res))

    def phi_of(f, z, mu):
        gl = z[hasL] - zl[hasL]
        gu = zu[hasU] - z[hasU]
        if np.any(gl <= 0) or np.any(gu <= 0):
            return np.inf
        val = f - mu * (np.log(gl).sum() + np.log(gu).sum())
        # IPOPT's damping of variables bounded on one side only (kappa_d = 1e-5)
        val += 1e-5 * mu * ((z - zl)[hasL & ~hasU].sum() + (zu - z)[hasU & ~hasL].sum())
        return val

    def grad_lagrangian(D, g, l0e, lke, l0i, lki):
        """(gradient in z of f + lambda' (c, d - s), without the bound multipliers)."""
        gu = g.copy()
        if b.m0e:
            gu += D["J0e"].T @ l0e
        if b.m0i:
            gu += D["J0i"].T @ l0i
        gu = gu + b.JA.rmatvec(D["A"], lke).sum(axis=0) + b.JIu.rmatvec(D["JIu"], lki).sum(axis=0)
        gY = b.JB.rmatvec(D["B"], lke) + b.JIy.rmatvec(D["JIy"], lki)
        return L.pack(gu, gY, -l0i, -lki)

    def central(z, vL, vU, mu):
        """The bound multipliers kept near the central path (IPOPT's kappa_sigma = 1e10)."""
        gapL = np.where(hasL, z - zl, 1.0)
        gapU = np.where(hasU, zu - z, 1.0)
        return (np.where(hasL, np.clip(vL, mu / (1e10 * gapL), 1e10 * mu / gapL), 0.0),
                np.where(hasU, np.clip(vU, mu / (1e10 * gapU), 1e10 * mu / gapU), 0.0))

    def pd_error(z, res, lam, vL, vU, mu):
        """The barrier problem's unscaled primal-dual error at z (IPOPT's soft
        restoration test): max of dual infeasibility, constraint violation and
        complementarity; and the derivatives and gradient evaluated there."""
        u, Y = L.unpack(z)[:2]
        D = b.derivatives(u, Y, 1.0, *lam)
        g = b.gradient(u)
        dual = grad_lagrangian(D, g, *lam) - vL + vU
        gl = np.where(hasL, z - zl, 0.0)
        gu = np.where(hasU, zu - z, 0.0)
        comp = max(np.abs(gl * vL - mu)[hasL].max(initial=0.0), np.abs(gu * vU - mu)[hasU].max(initial=0.0))
        err = max(float(np.abs(dual).max(initial=0.0)), max(float(np.abs(r).max(initial=0.0)) for r in res), comp)
        return err, D, g

    mu = float(opts["mu_init"])
    f, res = evaluate(z)
    # least-squares multipliers, as IPOPT's default (dropped when larger than 1e3)
    D = b.derivatives(*L.unpack(z)[:2], 0.0, l0e, lke, l0i, lki)
    g = b.gradient(L.unpack(z)[0])
    if kkt.factorise(D, np.zeros(b.n_u), np.zeros((S, b.n_y)), np.zeros(b.m0i), np.zeros((S, b.mki)), 1.0) == "ok":
        gz = L.pack(g, np.zeros((S, b.n_y)), np.zeros(b.m0i), np.zeros((S, b.mki))) - vL + vU
        ru, rY, rs0, rsk = L.unpack(-gz)
        step = kkt.solve(ru, rY, rs0, rsk, np.zeros(b.m0e), np.zeros((S, b.n_y)), np.zeros(b.m0i),
                         np.zeros((S, b.mki)))
        lam = [step[4], step[5], step[6], step[7]]
        if max(np.abs(x).max(initial=0.0) for x in lam) <= 1e3:
            l0e, lke, l0i, lki = lam
    theta0 = theta_of(res)
    theta_min, theta_max = 1e-4 * max(1.0, theta0), 1e4 * max(1.0, theta0)
    filt = []
    soft, soft_steps = 0, 0   # soft restoration steps in a row, and in all
    reuse = None              # the derivatives at the next point, where already evaluated
    dw_last = 0.0
    status, message, it = "max_iter", "maximum number of iterations reached", 0
    s_max = 100.0
    for it in range(int(opts["max_iter"]) + 1):
        u, Y, s0, sk = L.unpack(z)
        if reuse is not None:   # a soft restoration step evaluated them at this point
            D, g = reuse
            reuse = None
        else:
            D = b.derivatives(u, Y, 1.0, l0e, lke, l0i, lki)
            g = b.gradient(u)
        gL = grad_lagrangian(D, g, l0e, lke, l0i, lki)
        dual = gL - vL + vU
        nl = np.abs(np.concatenate([l0e, lke.ravel(), l0i, lki.ravel()])).sum()
        nv = np.abs(vL).sum() + np.abs(vU).sum()
        s_d = max(s_max, (nl + nv) / max(1, mE + mI + n_z)) / s_max
        s_c = max(s_max, nv / max(1, n_z)) / s_max
        gapL = np.where(hasL, z - zl, 0.0)
        gapU = np.where(hasU, zu - z, 0.0)
        inf_pr = max(float(np.abs(r).max(initial=0.0)) for r in res)
        inf_du = float(np.abs(dual).max(initial=0.0))

        def compl(m):
            a = np.abs(gapL * vL - m)[hasL].max(initial=0.0)
            return max(a, np.abs(gapU * vU - m)[hasU].max(initial=0.0))

        E0 = max(inf_du / s_d, inf_pr, compl(0.0) / s_c)
        if callback is not None and callback(it, f, inf_pr, inf_du, mu) is False:
            status, message = "user stop", "stopped by the callback"
            break
        if (E0 <= tol and inf_pr <= opts["constr_viol_tol"] and inf_du <= opts["dual_inf_tol"]
                and compl(0.0) <= opts["compl_inf_tol"]):
            status, message = "optimal", f"optimal to tol {tol:g} (scaled error {E0:.2e})"
            break
        if it == int(opts["max_iter"]):
            break
        while max(inf_du / s_d, inf_pr, compl(mu) / s_c) <= 10.0 * mu and mu > tol / 10:
            mu = max(tol / 10, min(0.2 * mu, mu ** 1.5))
            filt = []
        tau = max(0.99, 1.0 - mu)
        SigL = np.where(hasL, vL / np.where(hasL, gapL, 1.0), 0.0)
        SigU = np.where(hasU, vU / np.where(hasU, gapU, 1.0), 0.0)
        Sig = SigL + SigU
        bar = np.where(hasL, mu / np.where(hasL, gapL, 1.0), 0.0) - np.where(hasU, mu / np.where(hasU, gapU, 1.0), 0.0)
        r1 = -(gL - bar)
        ru, rY, rs0, rsk = L.unpack(r1)
        Su, SY, Ss0, Ssk = L.unpack(Sig)
        c0e, ce, r0i, rki = res
        # inertia correction
        dw, ok = 0.0, False
        try:
            for attempt in range(60):
                got = kkt.factorise(D, Su, SY, Ss0, Ssk, dw)
                if got == "ok":
                    ok = True
                    break
                if got == "singular":
                    break
                if dw == 0.0:
                    dw = 1e-4 if dw_last == 0.0 else max(1e-20, dw_last / 3)
                else:
                    dw *= 100.0 if dw_last == 0.0 else 8.0
                if dw > 1e40:
                    break
        except SingularBlock as exc:
            status, message = "error", f"a sample's equations are singular in its variables: {exc}"
            break
        if not ok:
            status, message = "error", "no Hessian shift gave the KKT system the right inertia"
            break
        if dw > 0:
            dw_last = dw
        du, dY, ds0, dsk, d0e, dke, d0i, dki = kkt.solve(ru, rY, rs0, rsk, -c0e, -ce, -r0i, -rki)
        dz = L.pack(du, dY, ds0, dsk)
        gl_safe = np.where(hasL, gapL, 1.0)
        gu_safe = np.where(hasU, gapU, 1.0)
        dvL = np.where(hasL, mu / gl_safe - vL - SigL * dz, 0.0)
        dvU = np.where(hasU, mu / gu_safe - vU + SigU * dz, 0.0)

        def max_step(x, dx, mask):
            neg = mask & (dx < 0)
            if not np.any(neg):
                return 1.0
            return float(min(1.0, np.min(-tau * x[neg] / dx[neg])))

        a_max = min(max_step(gapL, dz, hasL), max_step(gapU, -dz, hasU))
        a_z = min(max_step(vL, dvL, hasL), max_step(vU, dvU, hasU))
        # filter line search
        theta = theta_of(res)
        phi = phi_of(f, z, mu)
        gphi = float(np.dot(np.concatenate([g, np.zeros(n_z - b.n_u)]), dz)
                     - np.dot(bar, dz)
                     + 1e-5 * mu * (dz[hasL & ~hasU].sum() - dz[hasU & ~hasL].sum()))
        if gphi < 0:
            a_min = 0.05 * min(1e-5, 1e-8 * theta / -gphi, theta ** 1.1 / (-gphi) ** 2.3)
        else:
            a_min = 0.05 * 1e-5
        alpha, accepted, ftype = a_max, False, False
        while alpha >= a_min:
            zt = z + alpha * dz
            ft, rest = evaluate(zt)
            tht = theta_of(rest)
            pht = phi_of(ft, zt, mu)
            if np.isfinite(pht) and np.isfinite(tht) and tht <= theta_max and not any(
                    tht >= tf_ and pht >= pf_ for tf_, pf_ in filt):
                switching = gphi < 0 and alpha * (-gphi) ** 2.3 > theta ** 1.1
                if theta <= theta_min and switching:
                    if pht <= phi + 1e-8 * alpha * gphi:
                        accepted, ftype = True, True
                elif tht <= (1 - 1e-5) * theta or pht <= phi - 1e-8 * theta:
                    accepted = True
            if accepted:
                break
            alpha *= 0.5
        if not accepted and soft < 10:
            # IPOPT's soft restoration (at most 10 steps in a row): the step to the
            # largest primal and dual step that keeps the bounds, accepted when it
            # lowers the barrier problem's primal-dual error by a factor 1 - 1e-4
            a = min(a_max, a_z)
            zt = z + a * dz
            ft, rest = evaluate(zt)
            lam_t = [l0e + a * d0e, lke + a * dke, l0i + a * d0i, lki + a * dki]
            vLt, vUt = vL + a * dvL, vU + a * dvU
            E_now = max(inf_du, inf_pr, compl(mu))
            err, Dt, gt = pd_error(zt, rest, lam_t, vLt, vUt, mu) if np.isfinite(ft) else (np.inf, None, None)
            if err <= (1 - 1e-4) * E_now:
                reuse = (Dt, gt)
                soft += 1
                soft_steps += 1
                z, f, res = zt, ft, rest
                l0e, lke, l0i, lki = lam_t
                vL, vU = central(z, vLt, vUt, mu)
                continue
        if not accepted:
            status, message = "restoration needed", (f"the line search found no acceptable step at iteration {it} "
                                                     "(IPOPT would enter its restoration phase)")
            break
        soft = 0
        if not ftype:
            filt.append(((1 - 1e-5) * theta, phi - 1e-8 * theta))
        z = zt
        f, res = ft, rest
        l0e, lke, l0i, lki = l0e + alpha * d0e, lke + alpha * dke, l0i + alpha * d0i, lki + alpha * dki
        vL, vU = central(z, vL + a_z * dvL, vU + a_z * dvU, mu)
    if str(opts["honor_original_bounds"]) == "yes":
        z = np.clip(z, zl_orig, zu_orig)
    u, Y, _, _ = L.unpack(z)
    seconds = {
        "factorise": kkt.seconds_factorise, "backsolve": kkt.seconds_backsolve,
        "evaluate": b.seconds_eval, "total": _time.perf_counter() - t_start,
    }
    return IPMResult(u=u.copy(), Y=Y.copy(), status=status, message=message, iterations=it,
                     objective=b.objective(u), factorisations=kkt.factorisations, passes=kkt.passes,
                     soft_steps=soft_steps, seconds=seconds)
