/* fivelink fast kernel: the dedicated exact QP for
 *
 *     min sum_i h_i x_i^2   s.t.   R x = d,   0 <= x_i <= ub_i
 *
 * (x [N], R [mm], d [N.mm]; h from the criterion; ub = inf where uncapped, 0 for a removed
 * muscle), solved by a semi-smooth Newton method on the equilibrium multipliers lambda with
 * an exact line search (the dual is concave and piecewise quadratic), and a batch driver that
 * evaluates the CasADi-generated posture function, solves, and applies the reaction maps for
 * N postures on all threads. Mirrored line by line by fivelink/kernel/qp.py (the fallback
 * when no C compiler is found); every constant the two share (limits, status codes,
 * tolerances, units, layout offsets) comes from fl_config.h, which
 * fivelink/kernel/config.py writes at compile time.
 *
 * Dual: x(lambda) = clip(R^T lambda / (2h), 0, ub); gradient g = d - R x(lambda); Newton
 * matrix H = R_F diag(1/(2h_F)) R_F^T over the free muscles F. At convergence every KKT
 * condition but R x = d holds by construction (x_i = s_i / 2h_i on F, s_i <= 0 at the lower
 * bound, s_i >= 2 h_i ub_i at the upper bound), and R x = d is checked against the same
 * tolerance as fivelink.solution.Solution.check. An unbounded dual ray proves infeasibility
 * (Farkas) and stops the iteration early; the verdict "infeasible" is then given by
 * non-negative least squares with the tolerance of fivelink.solvers.check_feasible, so that
 * kernel and Python path agree. A feasible problem the Newton method did not solve is
 * reported as not converged, and Python falls back to the general backends.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "fl_config.h"

/* Cholesky solve of (A + reg I) y = b, A n x n symmetric (overwritten); b overwritten by y. */
static int chol_solve(int n, double *A, double *b, double reg) {
    for (int i = 0; i < n; ++i) A[i * n + i] += reg;
    for (int j = 0; j < n; ++j) {
        double s = A[j * n + j];
        for (int k = 0; k < j; ++k) s -= A[j * n + k] * A[j * n + k];
        if (!(s > 0.0)) return -1;
        double l = sqrt(s);
        A[j * n + j] = l;
        for (int i = j + 1; i < n; ++i) {
            double t = A[i * n + j];
            for (int k = 0; k < j; ++k) t -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = t / l;
        }
    }
    for (int i = 0; i < n; ++i) {
        double t = b[i];
        for (int k = 0; k < i; ++k) t -= A[i * n + k] * b[k];
        b[i] = t / A[i * n + i];
    }
    for (int i = n - 1; i >= 0; --i) {
        double t = b[i];
        for (int k = i + 1; k < n; ++k) t -= A[k * n + i] * b[k];
        b[i] = t / A[i * n + i];
    }
    return 0;
}

static double clip(double v, double hi) { return v < 0.0 ? 0.0 : (v > hi ? hi : v); }

/* x(lambda), the free set, and the gradient g = d - R x. R is n x m row-major. */
static void primal(int n, int m, const double *R, const double *d, const double *h,
                   const double *ub, const double *lam, double *s, double *x, int *free_,
                   double *g) {
    for (int i = 0; i < m; ++i) {
        double si = 0.0;
        for (int j = 0; j < n; ++j) si += R[j * m + i] * lam[j];
        s[i] = si;
        double u = si / (2.0 * h[i]);
        x[i] = clip(u, ub[i]);
        free_[i] = (u > 0.0 && u < ub[i]);
    }
    for (int j = 0; j < n; ++j) {
        double r = d[j];
        for (int i = 0; i < m; ++i) r -= R[j * m + i] * x[i];
        g[j] = r;
    }
}

/* The Newton direction: (R_F D R_F^T + reg I) delta = g, D = 1/(2h). */
static int newton(int n, int m, const double *R, const double *h, const int *free_,
                  const double *g, double *delta) {
    double H[FL_NMAX * FL_NMAX];
    double tr = 0.0;
    for (int a = 0; a < n; ++a)
        for (int b = 0; b <= a; ++b) {
            double t = 0.0;
            for (int i = 0; i < m; ++i)
                if (free_[i]) t += R[a * m + i] * R[b * m + i] / (2.0 * h[i]);
            H[a * n + b] = H[b * n + a] = t;
        }
    for (int a = 0; a < n; ++a) tr += H[a * n + a];
    for (int j = 0; j < n; ++j) delta[j] = g[j];
    double reg = FL_NEWTON_REG * (tr > 0.0 ? tr / n : 1.0) + FL_NEWTON_REG_FLOOR;
    for (int attempt = 0; attempt < FL_NEWTON_ATTEMPTS; ++attempt, reg *= FL_REG_GROWTH) {
        double A[FL_NMAX * FL_NMAX];
        memcpy(A, H, sizeof(double) * n * n);
        for (int j = 0; j < n; ++j) delta[j] = g[j];
        if (chol_solve(n, A, delta, reg) == 0) return 0;
    }
    return -1;
}

/* Exact maximization of psi(t) = dual(lambda + t delta) over t >= 0: psi' is piecewise linear
 * and non-increasing. Returns t* (> 0), or -1 if psi' stays positive (unbounded dual: the load
 * cannot be balanced), or 0 if there is no ascent. */
static double line_search(int m, const double *d, int n, const double *R, const double *h,
                          const double *ub, const double *s, const double *delta,
                          double *slope_inf_out) {
    double gr[FL_MMAX], bp[2 * FL_MMAX];
    int nb = 0;
    double slope = 0.0, scale = 0.0;
    for (int j = 0; j < n; ++j) {
        slope += delta[j] * d[j];
        scale += fabs(delta[j] * d[j]);
    }
    for (int i = 0; i < m; ++i) {
        double t = 0.0;
        for (int j = 0; j < n; ++j) t += R[j * m + i] * delta[j];
        gr[i] = t;
        double u = s[i] / (2.0 * h[i]);
        slope -= t * clip(u, ub[i]);
        if (t != 0.0) {
            double t0 = -s[i] / t, t1 = (2.0 * h[i] * ub[i] - s[i]) / t;
            if (t0 > 0.0) bp[nb++] = t0;
            if (isfinite(t1) && t1 > 0.0) bp[nb++] = t1;
        }
        scale += fabs(t) * (isfinite(ub[i]) ? ub[i] : fabs(u));
    }
    if (!(slope > 0.0)) return 0.0;
    for (int a = 1; a < nb; ++a) { /* insertion sort, nb <= 2 m */
        double v = bp[a];
        int b = a - 1;
        while (b >= 0 && bp[b] > v) {
            bp[b + 1] = bp[b];
            --b;
        }
        bp[b + 1] = v;
    }
    double tp = 0.0;
    for (int k = 0; k <= nb; ++k) {
        double tn = k < nb ? bp[k] : INFINITY;
        double mid = k < nb ? 0.5 * (tp + tn) : (tp > 0.0 ? 2.0 * tp + 1.0 : 1.0);
        double curv = 0.0;
        for (int i = 0; i < m; ++i) {
            double u = (s[i] + mid * gr[i]) / (2.0 * h[i]);
            if (u > 0.0 && u < ub[i]) curv += gr[i] * gr[i] / (2.0 * h[i]);
        }
        if (k == nb) {
            if (curv > 0.0) return tp + slope / curv;
            *slope_inf_out = slope / (scale > 0.0 ? scale : 1.0);
            return -1.0;
        }
        double next = slope - curv * (tn - tp);
        if (next <= 0.0) return curv > 0.0 ? tp + slope / curv : tn;
        slope = next;
        tp = tn;
    }
    return tp;
}

/* ------------------------------------------------------------ feasibility: Lawson-Hanson NNLS */

#define FL_RMAX (FL_NMAX + FL_MMAX)
#define FL_CMAX (2 * FL_MMAX)

/* min |A z - b| over z >= 0 (A: r x c row-major). Returns max |b - A z| (z in x). */
static double nnls(int r, int c, const double *A, const double *b, double *x) {
    int P[FL_CMAX];
    double z[FL_CMAX], w[FL_CMAX], res[FL_RMAX];
    double scale = 0.0;
    for (int j = 0; j < c; ++j) {
        P[j] = 0;
        x[j] = 0.0;
    }
    for (int i = 0; i < r; ++i)
        for (int j = 0; j < c; ++j) scale = fmax(scale, fabs(A[i * c + j]) * fabs(b[i]));
    double wtol = FL_NNLS_WTOL * (scale > 0.0 ? scale : 1.0);
    const int cap = FL_NNLS_ITER_PER_COLUMN * c + FL_NNLS_ITER_EXTRA;
    for (int outer = 0; outer < cap; ++outer) {
        for (int i = 0; i < r; ++i) {
            double t = b[i];
            for (int j = 0; j < c; ++j) t -= A[i * c + j] * x[j];
            res[i] = t;
        }
        int best = -1;
        double wmax = wtol;
        for (int j = 0; j < c; ++j) {
            double t = 0.0;
            for (int i = 0; i < r; ++i) t += A[i * c + j] * res[i];
            w[j] = t;
            if (!P[j] && t > wmax) {
                wmax = t;
                best = j;
            }
        }
        if (best < 0) break;
        P[best] = 1;
        for (int inner = 0; inner < cap; ++inner) {
            /* least squares on the passive set by the normal equations */
            int idx[FL_CMAX], np_ = 0;
            for (int j = 0; j < c; ++j)
                if (P[j]) idx[np_++] = j;
            double N[FL_CMAX * FL_CMAX], y[FL_CMAX];
            double tr = 0.0;
            for (int a = 0; a < np_; ++a) {
                double t = 0.0;
                for (int i = 0; i < r; ++i) t += A[i * c + idx[a]] * b[i];
                y[a] = t;
                for (int e = 0; e <= a; ++e) {
                    double u = 0.0;
                    for (int i = 0; i < r; ++i) u += A[i * c + idx[a]] * A[i * c + idx[e]];
                    N[a * np_ + e] = N[e * np_ + a] = u;
                }
                tr += N[a * np_ + a];
            }
            double Nc[FL_CMAX * FL_CMAX], reg = FL_NNLS_REG * (tr > 0.0 ? tr / np_ : 1.0);
            memcpy(Nc, N, sizeof(double) * np_ * np_);
            if (chol_solve(np_, Nc, y, reg) != 0) {
                P[best] = 0;
                break;
            }
            for (int refine = 0; refine < FL_NNLS_REFINE; ++refine) { /* iterative refinement: A^T A squares cond */
                double rr[FL_RMAX], dy[FL_CMAX];
                for (int i = 0; i < r; ++i) {
                    double t = b[i];
                    for (int a = 0; a < np_; ++a) t -= A[i * c + idx[a]] * y[a];
                    rr[i] = t;
                }
                for (int a = 0; a < np_; ++a) {
                    double t = 0.0;
                    for (int i = 0; i < r; ++i) t += A[i * c + idx[a]] * rr[i];
                    dy[a] = t;
                }
                memcpy(Nc, N, sizeof(double) * np_ * np_);
                if (chol_solve(np_, Nc, dy, reg) != 0) break;
                for (int a = 0; a < np_; ++a) y[a] += dy[a];
            }
            for (int j = 0; j < c; ++j) z[j] = 0.0;
            int ok = 1;
            for (int a = 0; a < np_; ++a) {
                z[idx[a]] = y[a];
                if (!(y[a] > 0.0)) ok = 0;
            }
            if (ok) {
                for (int j = 0; j < c; ++j) x[j] = z[j];
                break;
            }
            double alpha = 1.0;
            for (int a = 0; a < np_; ++a) {
                int j = idx[a];
                if (!(z[j] > 0.0)) {
                    double t = x[j] / (x[j] - z[j]);
                    if (t < alpha) alpha = t;
                }
            }
            for (int j = 0; j < c; ++j) {
                x[j] += alpha * (z[j] - x[j]);
                if (P[j] && x[j] <= 0.0) {
                    P[j] = 0;
                    x[j] = 0.0;
                }
            }
        }
    }
    double rmax = 0.0;
    for (int i = 0; i < r; ++i) {
        double t = b[i];
        for (int j = 0; j < c; ++j) t -= A[i * c + j] * x[j];
        rmax = fmax(rmax, fabs(t));
    }
    return rmax;
}

/* Can 0 <= x <= ub balance R x = d? The same criterion as fivelink.solvers.check_feasible:
 * the non-negative least-squares residual max |R x - d| <= 1e-7 N.mm max(1, max|d| / 1000).
 * Caps enter as rows x_i + y_i = ub_i (y_i >= 0), weighted like a moment arm of 1 mm. */
static int feasible(int n, int m, const double *R, const double *d, const double *ub) {
    double A[FL_RMAX * FL_CMAX], b[FL_RMAX], z[FL_CMAX];
    int col[FL_MMAX], nc = 0, ncap = 0;
    for (int i = 0; i < m; ++i)
        if (ub[i] > 0.0) {
            col[nc++] = i;
            if (isfinite(ub[i])) ++ncap;
        }
    int r = n + ncap, c = nc + ncap;
    double dmax = 0.0;
    for (int j = 0; j < n; ++j) dmax = fmax(dmax, fabs(d[j]));
    for (int k = 0; k < r * c; ++k) A[k] = 0.0;
    for (int j = 0; j < n; ++j) {
        b[j] = d[j];
        for (int a = 0; a < nc; ++a) A[j * c + a] = R[j * m + col[a]];
    }
    int row = n, slack = nc;
    for (int a = 0; a < nc; ++a) {
        int i = col[a];
        if (!isfinite(ub[i])) continue;
        A[row * c + a] = 1.0;
        A[row * c + slack] = 1.0;
        b[row] = ub[i];
        ++row;
        ++slack;
    }
    double res = nnls(r, c, A, b, z);
    return res <= FL_FEASIBILITY_TOL * fmax(1.0, dmax / FL_TOLERANCE_SCALE);
}

/* max |R x - d| (g = d - R x) and the tolerance of fivelink.solution.Solution.check:
 * 1e-9 N.mm, proportionally more for sums of moments above 1000 N.mm. */
static double residual_and_tolerance(int n, int m, const double *R, const double *d,
                                     const double *x, const double *g, double dmax, double *tol) {
    double gmax = 0.0, moments = dmax;
    for (int j = 0; j < n; ++j) {
        double row = fabs(d[j]);
        for (int i = 0; i < m; ++i) row += fabs(R[j * m + i]) * x[i];
        moments = fmax(moments, row);
        gmax = fmax(gmax, fabs(g[j]));
    }
    *tol = FL_RESIDUAL_TOL * fmax(1.0, moments / FL_TOLERANCE_SCALE);
    return gmax;
}

/* The QP on one sample. Returns a status; x (m), lam (n), iterations, residual max|Rx - d|. */
int fl_qp(int n, int m, const double *R, const double *d, const double *h, const double *ub,
          double *x, double *lam, int *iterations, double *residual) {
    double s[FL_MMAX], g[FL_NMAX], delta[FL_NMAX];
    int free_[FL_MMAX];
    if (n > FL_NMAX || m > FL_MMAX) return FL_TOO_LARGE;
    double dmax = 0.0;
    for (int j = 0; j < n; ++j) {
        if (!isfinite(d[j])) return FL_NOT_FINITE;
        dmax = fmax(dmax, fabs(d[j]));
    }
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < n; ++j)
            if (!isfinite(R[j * m + i])) return FL_NOT_FINITE;
    for (int j = 0; j < n; ++j) lam[j] = 0.0;
    *iterations = 0;
    /* start: every muscle free (the equality-constrained optimum) */
    for (int i = 0; i < m; ++i) free_[i] = ub[i] > 0.0;
    if (newton(n, m, R, h, free_, d, lam) != 0) return FL_NOT_CONVERGED;
    int status = FL_NOT_CONVERGED;
    double prev = INFINITY, lam0 = 0.0;
    for (int j = 0; j < n; ++j) lam0 = fmax(lam0, fabs(lam[j]));
    int stalls = 0;
    for (int it = 1; it <= FL_MAXIT; ++it) {
        *iterations = it;
        primal(n, m, R, d, h, ub, lam, s, x, free_, g);
        double tol, gmax = residual_and_tolerance(n, m, R, d, x, g, dmax, &tol);
        if (gmax <= FL_CONVERGED_FRACTION * tol || (gmax <= tol && stalls >= FL_STALLS)) {
            status = FL_SOLVED;
            break;
        }
        if (gmax >= prev) ++stalls;
        prev = fmin(prev, gmax);
        if (newton(n, m, R, h, free_, g, delta) != 0) break;
        double slope_inf = 0.0;
        double t = line_search(m, d, n, R, h, ub, s, delta, &slope_inf);
        if (t < 0.0) break; /* an unbounded dual ray: NNLS below gives the verdict */
        if (t == 0.0) {
            status = gmax <= tol ? FL_SOLVED : FL_NOT_CONVERGED;
            break;
        }
        double lmax = 0.0;
        for (int j = 0; j < n; ++j) {
            lam[j] += t * delta[j];
            lmax = fmax(lmax, fabs(lam[j]));
        }
        if (lmax > FL_DIVERGENCE * fmax(1.0, lam0)) break; /* diverging: the dual is unbounded */
    }
    /* polish: full Newton steps on the final free set, kept while they lower the residual */
    for (int pol = 0; pol < FL_POLISH_STEPS && status == FL_SOLVED; ++pol) {
        double trial[FL_NMAX], s2[FL_MMAX], x2[FL_MMAX], g2[FL_NMAX];
        int free2[FL_MMAX];
        primal(n, m, R, d, h, ub, lam, s, x, free_, g);
        double g0 = 0.0, g1 = 0.0;
        for (int j = 0; j < n; ++j) g0 = fmax(g0, fabs(g[j]));
        if (g0 == 0.0 || newton(n, m, R, h, free_, g, delta) != 0) break;
        for (int j = 0; j < n; ++j) trial[j] = lam[j] + delta[j];
        primal(n, m, R, d, h, ub, trial, s2, x2, free2, g2);
        for (int j = 0; j < n; ++j) g1 = fmax(g1, fabs(g2[j]));
        if (!(g1 < g0)) break;
        for (int j = 0; j < n; ++j) lam[j] = trial[j];
    }
    primal(n, m, R, d, h, ub, lam, s, x, free_, g);
    double tol, gmax = residual_and_tolerance(n, m, R, d, x, g, dmax, &tol);
    *residual = gmax;
    if (status == FL_SOLVED && !(gmax <= tol)) status = FL_CHECK_FAILED;
    if (status != FL_SOLVED && !feasible(n, m, R, d, ub)) status = FL_INFEASIBLE;
    return status;
}

/* ----------------------------------------------------------------- the posture function */
#ifndef FL_QP_ONLY /* the QP-only library (the exact backend of fivelink.solvers) stops here */

typedef long long int casadi_int;
extern int posture_map(const double **arg, double **res, casadi_int *iw, double *w, int mem);
extern int posture_map_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                            casadi_int *sz_w);

/* Layout offsets into the posture function's output (the lay array, filled by Python):
 * L_NDOF, L_M, L_NOUT, ... enumerated in fl_config.h. */
#define FL_NR (3 * FL_N_SURFACES)       /* reaction rows: surfaces x (x, y, z) */
#define FL_NFRAME (9 * FL_N_SURFACES)   /* joint frames: surfaces x 3 x 3 */

typedef struct {
    casadi_int *iw;
    double *w;
    double *out;
} fl_work;

static int work_alloc(fl_work *wk, int n_out) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    posture_map_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    wk->iw = (casadi_int *)malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
    wk->w = (double *)malloc(sizeof(double) * (sz_w > 0 ? sz_w : 1));
    wk->out = (double *)malloc(sizeof(double) * n_out);
    return wk->iw && wk->w && wk->out ? 0 : -1;
}

static void work_free(fl_work *wk) {
    free(wk->iw);
    free(wk->w);
    free(wk->out);
}

static void eval_one(const double *q, const double *p, fl_work *wk, double *out) {
    const double *arg[2] = {q, p};
    double *res[1] = {out};
    posture_map(arg, res, wk->iw, wk->w, 0);
}

/* Run fn(k, work, ctx) for k = 0..N-1 on nthreads threads, each with its own work arrays. */
typedef void (*fl_sample_fn)(int k, fl_work *wk, const void *ctx);

static int for_samples(int N, int nthreads, int n_out, fl_sample_fn fn, const void *ctx) {
    int failed = 0;
    if (nthreads == 1 || N == 1) { /* no parallel region: one posture costs a few us */
        fl_work wk;
        if (work_alloc(&wk, n_out) != 0) {
            failed = 1;
        } else {
            for (int k = 0; k < N; ++k) fn(k, &wk, ctx);
        }
        work_free(&wk);
        return failed;
    }
#pragma omp parallel num_threads(nthreads) reduction(| : failed)
    {
        fl_work wk;
        if (work_alloc(&wk, n_out) != 0) {
            failed = 1;
        } else {
#pragma omp for schedule(static)
            for (int k = 0; k < N; ++k) fn(k, &wk, ctx);
        }
        work_free(&wk);
    }
    return failed;
}

typedef struct {
    const int *lay;
    const double *q, *p;
    long q_stride, p_stride;
    double *out;
} eval_ctx;

static void eval_sample(int k, fl_work *wk, const void *vctx) {
    const eval_ctx *c = (const eval_ctx *)vctx;
    eval_one(c->q + k * c->q_stride, c->p + k * c->p_stride, wk, c->out + (long)k * c->lay[L_NOUT]);
}

/* Posture outputs of N samples (rows of out, n_out each); q_stride / p_stride 0 broadcast. */
int fl_eval_batch(int N, int nthreads, const int *lay, const double *q, long q_stride,
                  const double *p, long p_stride, double *out) {
    eval_ctx c = {lay, q, p, q_stride, p_stride, out};
    return for_samples(N, nthreads, lay[L_NOUT], eval_sample, &c);
}

typedef struct {
    const int *lay;
    const double *q, *qlo, *qhi, *p, *load, *h, *ub;
    long q_stride, p_stride, load_stride, h_stride, ub_stride;
    int check_range;
    double *forces, *residual, *rforce, *rmoment, *lam_out, *frames, *outs, *mu, *nu, *hinge;
    int *status, *iters;
} solve_ctx;

/* The rest of a solution's record (solve_sample, when asked for): the bound multipliers
 * from the gradient g = 2 h x - R^T lam (mu = g where x = 0, nu = -g where x = ub; the
 * kernel's forces are the primal of its multipliers, x = clip(R^T lam / 2h, 0, ub), so both
 * are non-negative and complementary by construction), and per equilibrium DOF j the moment
 * [N.m] of its surface's reaction (force F [N], moment M [N.m] about the surface centre c)
 * about its axis (point a, unit u): (M + (c - a) x F) . u, zero at equilibrium (the formula
 * of fivelink.reactions._moment_about, the same operations). */
static void solution_record(const int *lay, int n, int m, const double *R, const double *h,
                            const double *ub, const double *x, const double *lam,
                            const double *o, const double *rf, const double *mo_nm,
                            double *mu, double *nu, double *hinge) {
    for (int i = 0; i < m; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) s += R[j * m + i] * lam[j];
        double g = 2.0 * h[i] * x[i] - s;
        int lower = x[i] <= 0.0, upper = !lower && x[i] >= ub[i];
        mu[i] = lower ? g : 0.0;
        nu[i] = upper ? -g : 0.0;
    }
    for (int j = 0; j < n; ++j) {
        int sf = lay[L_SIZE + j];
        const double *F = rf + 3 * sf, *M = mo_nm + 3 * sf, *c = o + lay[L_CENTRE] + 3 * sf;
        const double *a = o + lay[L_AXPT] + 3 * j, *u = o + lay[L_AXDIR] + 3 * j;
        double rx = c[0] - a[0], ry = c[1] - a[1], rz = c[2] - a[2];
        hinge[j] = (M[0] + ry * F[2] - rz * F[1]) * u[0] + (M[1] + rz * F[0] - rx * F[2]) * u[1] +
                   (M[2] + rx * F[1] - ry * F[0]) * u[2];
    }
}

static void solve_sample(int k, fl_work *wk, const void *vctx) {
    const solve_ctx *c = (const solve_ctx *)vctx;
    const int *lay = c->lay;
    int n = lay[L_NDOF], m = lay[L_M];
    const double *qk = c->q + k * c->q_stride, *pk = c->p + k * c->p_stride;
    const double *hk = c->h + k * c->h_stride, *uk = c->ub + k * c->ub_stride;
    double lk = c->load[k * c->load_stride];
    double *xk = c->forces + (long)k * m, *lamk = c->lam_out + (long)k * n;
    double *rf = c->rforce + (long)k * FL_NR, *rm = c->rmoment + (long)k * FL_NR;
    double *fr = c->frames + (long)k * FL_NFRAME;
    int st = FL_SOLVED;
    for (int i = 0; i < m; ++i) xk[i] = 0.0;
    for (int j = 0; j < FL_NR; ++j) rf[j] = rm[j] = NAN;
    for (int j = 0; j < FL_NFRAME; ++j) fr[j] = NAN;
    c->residual[k] = NAN;
    c->iters[k] = 0;
    for (int j = 0; j < FL_N_ANGLES; ++j) {
        if (!isfinite(qk[j])) st = FL_NOT_FINITE;
        else if (c->check_range &&
                 (qk[j] < c->qlo[j] - FL_RANGE_SLACK || qk[j] > c->qhi[j] + FL_RANGE_SLACK))
            st = FL_OUT_OF_RANGE;
    }
    if (!isfinite(lk) || lk < 0.0) st = FL_NOT_FINITE;
    if (st == FL_SOLVED) {
        double *o = wk->out;
        eval_one(qk, pk, wk, o);
        if (c->outs) memcpy(c->outs + (long)k * lay[L_NOUT], o, sizeof(double) * lay[L_NOUT]);
        for (int j = 0; j < FL_NFRAME; ++j) fr[j] = o[lay[L_FRAME] + j];
        for (int b = 0; b < lay[L_NBLOCKS]; ++b)
            if (!(o[lay[L_MARGIN] + b] > 0.0)) st = FL_BAD_GEOMETRY;
        if (st == FL_SOLVED) {
            double R[FL_NMAX * FL_MMAX], d[FL_NMAX];
            for (int j = 0; j < n; ++j) {
                /* the units of fivelink.kernel.posture_map.scaled_equilibrium, same operations */
                d[j] = -(lk * o[lay[L_TAU] + j]) / FL_NM_PER_NMM;
                for (int i = 0; i < m; ++i)
                    R[j * m + i] = o[lay[L_ARM] + j * m + i] / FL_M_PER_MM;
            }
            st = fl_qp(n, m, R, d, hk, uk, xk, lamk, &c->iters[k], &c->residual[k]);
            if (st != FL_SOLVED)
                for (int i = 0; i < m; ++i) xk[i] = 0.0; /* no forces without a solution */
            if (st == FL_SOLVED) {
                double mo_nm[FL_NR];
                for (int r = 0; r < FL_NR; ++r) {
                    double f = o[lay[L_FLOAD] + r] * lk, mo = o[lay[L_MLOAD] + r] * lk;
                    for (int i = 0; i < m; ++i) {
                        f += o[lay[L_FMAP] + i * FL_NR + r] * xk[i];
                        mo += o[lay[L_MMAP] + i * FL_NR + r] * xk[i];
                    }
                    rf[r] = f;
                    mo_nm[r] = mo;
                    rm[r] = mo / FL_NM_PER_NMM;
                }
                if (c->mu)
                    solution_record(lay, n, m, R, hk, uk, xk, lamk, o, rf, mo_nm,
                                    c->mu + (long)k * m, c->nu + (long)k * m,
                                    c->hinge + (long)k * n);
            }
        }
    }
    c->status[k] = st;
}

/* Solve N postures: evaluate, check, build the QP in mm, N, N.mm, solve, apply the reaction
 * maps. Per-sample arrays have strides (0 = broadcast). Outputs: forces (N, m) [N], status
 * (N,), residual (N,) [N.mm], reaction forces (N, 3, 3) [N] and moments (N, 3, 3) [N.mm] in
 * the trapezium frame, multipliers (N, n_dof), iterations (N,), the joint surfaces' frames
 * (N, 27) as the posture function gives them (NaN where the posture was not evaluated), and,
 * unless outs is NULL, the posture function's whole output (N, n_out) (left as it was where
 * the posture was not evaluated). */
int fl_solve_batch(int N, int nthreads, const int *lay, const double *q, long q_stride,
                   const double *qlo, const double *qhi, int check_range, const double *p,
                   long p_stride, const double *load, long load_stride, const double *h,
                   long h_stride, const double *ub, long ub_stride, double *forces, int *status,
                   double *residual, double *rforce, double *rmoment, double *lam_out,
                   int *iters, double *frames, double *outs, double *mu, double *nu,
                   double *hinge) {
    solve_ctx c = {lay, q, qlo, qhi, p, load, h, ub, q_stride, p_stride, load_stride,
                   h_stride, ub_stride, check_range, forces, residual, rforce, rmoment,
                   lam_out, frames, outs, mu, nu, hinge, status, iters};
    return for_samples(N, nthreads, lay[L_NOUT], solve_sample, &c);
}
#endif /* FL_QP_ONLY */
