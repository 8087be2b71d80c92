"""The dedicated exact QP in NumPy: the same algorithm as ``fl_qp`` in ``fl_kernel.c``, line by
line, for machines without a C compiler (and as the readable statement of the method).

``min sum h_i x_i^2  s.t.  R x = d, 0 <= x <= ub`` (x [N], R [mm], d [N·mm]); semi-smooth
Newton on the multipliers with an exact line search; see the C file's header.
"""

from __future__ import annotations

import math

import numpy as np

from ..tolerances import feasibility_tolerance, residual_tolerance

#: Status codes, in code order (``fl_config.h`` enumerates the same names as ``FL_<NAME>``).
STATUS_NAMES = (
    "SOLVED",
    "INFEASIBLE",
    "NOT_CONVERGED",
    "CHECK_FAILED",
    "BAD_GEOMETRY",
    "NOT_FINITE",
    "OUT_OF_RANGE",
    "TOO_LARGE",
)
(
    SOLVED,
    INFEASIBLE,
    NOT_CONVERGED,
    CHECK_FAILED,
    BAD_GEOMETRY,
    NOT_FINITE,
    OUT_OF_RANGE,
    TOO_LARGE,
) = range(len(STATUS_NAMES))
#: The kernel's fixed work arrays: at most this many muscles and equilibrium DOFs.
MAX_MUSCLES = 32
MAX_DOF = 8
#: Newton iterations at most.
MAXIT = 60
#: Newton matrix regularization, relative to its mean diagonal, plus an absolute floor; it
#: grows by REG_GROWTH on each of NEWTON_ATTEMPTS failed factorizations.
NEWTON_REG = 1e-13
NEWTON_REG_FLOOR = 1e-300
NEWTON_ATTEMPTS = 6
REG_GROWTH = 1e3
#: Converged when the residual is this fraction of its tolerance (or within it after
#: STALLS iterations without progress).
CONVERGED_FRACTION = 1e-6
STALLS = 3
#: Multipliers this many times their start (at least 1): a diverging, unbounded dual.
DIVERGENCE = 1e8
#: Full Newton steps tried on the final free set.
POLISH_STEPS = 3
#: NNLS: the normal equations' regularization (relative), the multiplier threshold
#: (relative to max |A| |b|), and passes of iterative refinement.
NNLS_REG = 1e-14
NNLS_WTOL = 1e-13
NNLS_REFINE = 2
#: NNLS: the cap on its outer iterations (a column joins the passive set in each) and on the
#: inner ones of each: NNLS_ITER_PER_COLUMN x columns + NNLS_ITER_EXTRA (Lawson & Hanson's
#: 3 n; never reached on the thumb's problems).
NNLS_ITER_PER_COLUMN = 3
NNLS_ITER_EXTRA = 3
#: Reason of each status code (``BatchResult.status``).
STATUS_REASONS = {
    SOLVED: "solved: equilibrium residual and KKT conditions hold",
    INFEASIBLE: "no admissible muscle forces balance the load (non-negative least squares)",
    NOT_CONVERGED: "the exact kernel did not converge (near-infeasible or degenerate)",
    CHECK_FAILED: "the equilibrium residual check failed",
    BAD_GEOMETRY: "a tendon building block has no valid geometry in this posture",
    NOT_FINITE: "a non-finite or negative input (angle or load)",
    OUT_OF_RANGE: "a joint angle lies outside its range",
    TOO_LARGE: f"more than {MAX_MUSCLES} muscles or {MAX_DOF} equilibrium DOFs",
}


def _primal(R, d, h, ub, lam):
    s = R.T @ lam
    u = s / (2.0 * h)
    x = np.minimum(np.maximum(u, 0.0), ub)
    free = (u > 0.0) & (u < ub)
    return s, x, free, d - R @ x


def _newton(R, h, free, g):
    n = R.shape[0]
    rf = R[:, free]
    H = (rf / (2.0 * h[free])) @ rf.T  # noqa: N806
    tr = float(np.trace(H))
    reg = NEWTON_REG * (tr / n if tr > 0 else 1.0) + NEWTON_REG_FLOOR
    for _ in range(NEWTON_ATTEMPTS):
        try:
            c = np.linalg.cholesky(H + reg * np.eye(n))
            return np.linalg.solve(c.T, np.linalg.solve(c, g))
        except np.linalg.LinAlgError:
            reg *= REG_GROWTH
    return None


def _line_search(R, d, h, ub, s, delta):
    gr = R.T @ delta
    u0 = s / (2.0 * h)
    slope = float(delta @ d - gr @ np.minimum(np.maximum(u0, 0.0), ub))
    finite_ub = np.isfinite(ub)
    scale = float(
        np.sum(np.abs(delta * d)) + np.sum(np.abs(gr) * np.where(finite_ub, ub, np.abs(u0)))
    )
    if not slope > 0.0:
        return 0.0, 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = -s / gr
        t1 = (2.0 * h * ub - s) / gr
    nz = gr != 0.0
    bp = np.sort(np.concatenate([t0[nz & (t0 > 0)], t1[nz & np.isfinite(t1) & (t1 > 0)]]))
    tp = 0.0
    for k in range(len(bp) + 1):
        last = k == len(bp)
        tn = math.inf if last else float(bp[k])
        mid = (2.0 * tp + 1.0 if tp > 0 else 1.0) if last else 0.5 * (tp + tn)
        um = (s + mid * gr) / (2.0 * h)
        fr = (um > 0.0) & (um < ub)
        curv = float(np.sum(gr[fr] ** 2 / (2.0 * h[fr])))
        if last:
            if curv > 0.0:
                return tp + slope / curv, 0.0
            return -1.0, slope / (scale if scale > 0 else 1.0)
        nxt = slope - curv * (tn - tp)
        if nxt <= 0.0:
            return (tp + slope / curv if curv > 0.0 else tn), 0.0
        slope, tp = nxt, tn
    return tp, 0.0


def nnls(A, b):  # noqa: N803
    """Lawson-Hanson: min |A z - b| over z >= 0; (z, max |b - A z|). As ``nnls`` in C."""
    r, c = A.shape
    x = np.zeros(c)
    passive = np.zeros(c, dtype=bool)
    scale = float(np.max(np.abs(A) * np.abs(b)[:, None], initial=0.0))
    wtol = NNLS_WTOL * (scale if scale > 0 else 1.0)
    cap = NNLS_ITER_PER_COLUMN * c + NNLS_ITER_EXTRA
    for _ in range(cap):
        w = A.T @ (b - A @ x)
        cand = np.where(~passive & (w > wtol), w, -np.inf)
        if not np.isfinite(cand.max(initial=-np.inf)):
            break
        best = int(np.argmax(cand))
        passive[best] = True
        for _ in range(cap):
            idx = np.flatnonzero(passive)
            ap = A[:, idx]
            nmat = ap.T @ ap
            tr = float(np.trace(nmat))
            try:
                ch = np.linalg.cholesky(
                    nmat + NNLS_REG * (tr / len(idx) if tr > 0 else 1.0) * np.eye(len(idx))
                )
            except np.linalg.LinAlgError:
                passive[best] = False
                break
            y = np.linalg.solve(ch.T, np.linalg.solve(ch, ap.T @ b))
            for _ in range(NNLS_REFINE):  # iterative refinement: the normal equations square cond
                y = y + np.linalg.solve(ch.T, np.linalg.solve(ch, ap.T @ (b - ap @ y)))
            z = np.zeros(c)
            z[idx] = y
            if np.all(y > 0.0):
                x = z
                break
            bad = idx[~(y > 0.0)]
            alpha = min(1.0, float(np.min(x[bad] / (x[bad] - z[bad]))))
            x = x + alpha * (z - x)
            drop = passive & (x <= 0.0)
            passive[drop] = False
            x[drop] = 0.0
    return x, float(np.max(np.abs(b - A @ x), initial=0.0))


def feasible(R, d, ub) -> bool:  # noqa: N803
    """Can 0 <= x <= ub balance R x = d (the tolerance of ``solvers.check_feasible``)?"""
    n = R.shape[0]
    cols = np.flatnonzero(ub > 0.0)
    caps = [i for i in cols if np.isfinite(ub[i])]
    A = np.zeros((n + len(caps), len(cols) + len(caps)))  # noqa: N806
    A[:n, : len(cols)] = R[:, cols]
    b = np.concatenate([d, [ub[i] for i in caps]])
    for k, i in enumerate(caps):
        A[n + k, list(cols).index(i)] = 1.0
        A[n + k, len(cols) + k] = 1.0
    return nnls(A, b)[1] <= feasibility_tolerance(d)


def solve_qp(R, d, h, ub):
    """(status, x [N], lambda, iterations, residual max|Rx - d| [N·mm])."""
    R, d, h, ub = (np.asarray(a, dtype=float) for a in (R, d, h, ub))  # noqa: N806
    n, m = R.shape
    lam = np.zeros(n)
    if n > MAX_DOF or m > MAX_MUSCLES:
        return TOO_LARGE, np.zeros(m), lam, 0, math.nan
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(R))):
        return NOT_FINITE, np.zeros(m), lam, 0, math.nan
    step = _newton(R, h, ub > 0.0, d)
    if step is None:
        return NOT_CONVERGED, np.zeros(m), lam, 0, math.nan
    lam = step
    lam0 = float(np.max(np.abs(lam), initial=0.0))
    status, prev, stalls, it = NOT_CONVERGED, math.inf, 0, 0
    for it in range(1, MAXIT + 1):  # noqa: B007 (the count is returned)
        s, x, free, g = _primal(R, d, h, ub, lam)
        gmax = float(np.max(np.abs(g), initial=0.0))
        tol = residual_tolerance(R, x, d)
        if gmax <= CONVERGED_FRACTION * tol or (gmax <= tol and stalls >= STALLS):
            status = SOLVED
            break
        if gmax >= prev:
            stalls += 1
        prev = min(prev, gmax)
        delta = _newton(R, h, free, g)
        if delta is None:
            break
        t, _slope_inf = _line_search(R, d, h, ub, s, delta)
        if t < 0.0:
            break  # an unbounded dual ray: NNLS below gives the verdict
        if t == 0.0:
            status = SOLVED if gmax <= tol else NOT_CONVERGED
            break
        lam = lam + t * delta
        if float(np.max(np.abs(lam))) > DIVERGENCE * max(1.0, lam0):
            break  # diverging: the dual is unbounded
    for _ in range(POLISH_STEPS):  # polish: full Newton steps on the final free set, while they help
        if status != SOLVED:
            break
        s, x, free, g = _primal(R, d, h, ub, lam)
        g0 = float(np.max(np.abs(g), initial=0.0))
        delta = _newton(R, h, free, g) if g0 > 0.0 else None
        if delta is None:
            break
        trial = lam + delta
        g1 = float(np.max(np.abs(_primal(R, d, h, ub, trial)[3]), initial=0.0))
        if not g1 < g0:
            break
        lam = trial
    s, x, free, g = _primal(R, d, h, ub, lam)
    gmax = float(np.max(np.abs(g), initial=0.0))
    if status == SOLVED and not gmax <= residual_tolerance(R, x, d):
        status = CHECK_FAILED
    if status != SOLVED and not feasible(R, d, ub):
        status = INFEASIBLE
    return status, x, lam, it, gmax
