/* Compiled inner loop of the batched parameter homotopy (synthesis.homotopy.kernels).
 *
 * For each row i (a path at the point X_i, parameter-path position s_i, of instance
 * member_i) it evaluates, in the order of synthesis/homotopy/system.py:
 *
 *   p(s), dp/ds   the parameters along the path, rational in s:
 *                 p_j(s) = N_j(s) / D_{u_j}(s)   (numerators and denominators by power of s)
 *   c(p), dc/ds   the term coefficients, a PolynomialMap of p (monomials of p along its
 *                 monomial tree, forward mode for the derivative: d(u v) = du v + u dv)
 *   H, H_s, dH/dX the homogenized system's terms: H = sum_k c_k X^{e_k}, its Jacobian from
 *                 the differentiated terms, and A = dH/dX Q (Q: basis of the patches'
 *                 tangent space, stored sparse)
 *
 * and solves the linearized system A y = b by Gaussian elimination with partial pivoting
 * (largest |re| + |im|, as LAPACK's izamax), for b = -H (Newton) and/or b = -H_s ds/dtau
 * (the velocity of the Davidenko equation), returning dX = Q y. Rows are independent:
 * a row's result does not depend on the other rows. Every operation is plain IEEE double
 * arithmetic (no fast-math), so the results are those of the same formulas in numpy up
 * to the order of summation.
 *
 * track() runs the whole tracker of synthesis/homotopy/tracker.py (track, advance, newton) on
 * that evaluation for paths along s = 1 - tau: groups of LANES paths step together, each with
 * its own step size, a lane taking the next path when its own ends; the coefficients of a
 * stage are shared by its solves (k2 and k3 at s(tau + h/2); k4 and Newton at s(tau + h)).
 * The same formulas as the Python loop, rounded slightly differently (|z| as sqrt(re^2 + im^2),
 * real scalings without the complex product's zero terms).
 *
 * The interface is the buffer protocol only (no numpy headers): C-contiguous arrays of
 * int64, float64 and complex128, checked by item size.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef double complex cplx;

typedef struct {
    /* parameters along the path */
    Py_ssize_t n_p, p_deg, p_groups, d_deg;
    int64_t *p_uses; /* (n_p,) denominator of each parameter */
    /* PolynomialMap of the coefficients */
    Py_ssize_t n_pmono, n_plev, n_tc, n_out, n_present;
    int64_t *pl_idx, *pl_parent, *pl_var; /* monomial tree, in order */
    int64_t *t_mono;                      /* (n_tc,) monomial of each coefficient term, sorted by output */
    double *t_coef;                       /* (n_tc,) its value */
    int64_t *t_starts, *t_present;        /* groups of consecutive terms -> output */
    /* the homogenized system */
    Py_ssize_t nx, n_xmono, n_xlev, n_terms, n_eq, n_d, n_dgroups;
    int64_t *xl_idx, *xl_parent, *xl_var;
    int64_t *term_coef; /* (n_terms,) coefficient index (original order) of each sorted term */
    int64_t *term_mono, *eq_starts;
    int64_t *d_coef; /* (n_d,) coefficient index of each derivative term */
    double *d_factor;
    int64_t *d_mono, *d_starts, *d_targets;
    /* tangent basis Q (nx, n) as triplets */
    Py_ssize_t n, n_q;
    int64_t *q_row, *q_col;
    cplx *q_val;
    int64_t *q_rowptr; /* (nx + 1,): the entries of Q's row r are q_rowptr[r] .. q_rowptr[r + 1] - 1 */
} Plan;

static void plan_free(PyObject *cap) {
    Plan *P = (Plan *)PyCapsule_GetPointer(cap, "synthesis.kernels.plan");
    if (!P) return;
    void **fields[] = {(void **)&P->p_uses, (void **)&P->pl_idx, (void **)&P->pl_parent, (void **)&P->pl_var,
                       (void **)&P->t_mono, (void **)&P->t_coef, (void **)&P->t_starts, (void **)&P->t_present,
                       (void **)&P->xl_idx, (void **)&P->xl_parent, (void **)&P->xl_var, (void **)&P->term_coef,
                       (void **)&P->term_mono, (void **)&P->eq_starts, (void **)&P->d_coef, (void **)&P->d_factor,
                       (void **)&P->d_mono, (void **)&P->d_starts, (void **)&P->d_targets, (void **)&P->q_row,
                       (void **)&P->q_col, (void **)&P->q_val, (void **)&P->q_rowptr};
    for (size_t k = 0; k < sizeof(fields) / sizeof(fields[0]); k++) free(*fields[k]);
    free(P);
}

/* copy a contiguous buffer of the given item size; returns the element count or -1 */
static Py_ssize_t copy_buffer(PyObject *obj, Py_ssize_t itemsize, void **dst) {
    Py_buffer v;
    if (PyObject_GetBuffer(obj, &v, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    if (v.itemsize != itemsize) {
        PyErr_Format(PyExc_TypeError, "kernel plan: an array has item size %zd, expected %zd", v.itemsize, itemsize);
        PyBuffer_Release(&v);
        return -1;
    }
    Py_ssize_t n = v.len / itemsize;
    *dst = malloc(v.len > 0 ? (size_t)v.len : 1);
    if (!*dst) {
        PyBuffer_Release(&v);
        PyErr_NoMemory();
        return -1;
    }
    memcpy(*dst, v.buf, (size_t)v.len);
    PyBuffer_Release(&v);
    return n;
}

static PyObject *make_plan(PyObject *self, PyObject *args) {
    PyObject *o[22];
    Py_ssize_t p_deg, d_deg, p_groups, nx, n, n_eq;
    if (!PyArg_ParseTuple(args, "nnnnnnOOOOOOOOOOOOOOOOOOOOOO", &p_deg, &d_deg, &p_groups, &nx, &n, &n_eq, &o[0], &o[1],
                          &o[2], &o[3], &o[4], &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &o[12], &o[13],
                          &o[14], &o[15], &o[16], &o[17], &o[18], &o[19], &o[20], &o[21]))
        return NULL;
    Plan *P = calloc(1, sizeof(Plan));
    if (!P) return PyErr_NoMemory();
    PyObject *cap = PyCapsule_New(P, "synthesis.kernels.plan", plan_free);
    if (!cap) {
        free(P);
        return NULL;
    }
    P->p_deg = p_deg;
    P->d_deg = d_deg;
    P->p_groups = p_groups;
    P->nx = nx;
    P->n = n;
    P->n_eq = n_eq;
    Py_ssize_t c;
#define TAKE(k, size, field, count)                                    \
    if ((c = copy_buffer(o[k], size, (void **)&P->field)) < 0) goto fail; \
    count = c;
    Py_ssize_t dummy;
    TAKE(0, 8, p_uses, P->n_p);
    TAKE(1, 8, pl_idx, P->n_plev);
    TAKE(2, 8, pl_parent, dummy);
    TAKE(3, 8, pl_var, dummy);
    TAKE(4, 8, t_mono, P->n_tc);
    TAKE(5, 8, t_coef, dummy);
    TAKE(6, 8, t_starts, P->n_present);
    TAKE(7, 8, t_present, dummy);
    TAKE(8, 8, xl_idx, P->n_xlev);
    TAKE(9, 8, xl_parent, dummy);
    TAKE(10, 8, xl_var, dummy);
    TAKE(11, 8, term_coef, P->n_terms);
    TAKE(12, 8, term_mono, dummy);
    TAKE(13, 8, eq_starts, dummy);
    TAKE(14, 8, d_coef, P->n_d);
    TAKE(15, 8, d_factor, dummy);
    TAKE(16, 8, d_mono, dummy);
    TAKE(17, 8, d_starts, P->n_dgroups);
    TAKE(18, 8, d_targets, dummy);
    TAKE(19, 8, q_row, P->n_q);
    TAKE(20, 8, q_col, dummy);
    TAKE(21, 16, q_val, dummy);
#undef TAKE
    (void)dummy;
    /* monomial counts: one more than the largest index */
    P->n_pmono = 1;
    for (Py_ssize_t k = 0; k < P->n_plev; k++)
        if (P->pl_idx[k] + 1 > P->n_pmono) P->n_pmono = P->pl_idx[k] + 1;
    for (Py_ssize_t k = 0; k < P->n_tc; k++)
        if (P->t_mono[k] + 1 > P->n_pmono) P->n_pmono = P->t_mono[k] + 1;
    P->n_xmono = 1;
    for (Py_ssize_t k = 0; k < P->n_xlev; k++)
        if (P->xl_idx[k] + 1 > P->n_xmono) P->n_xmono = P->xl_idx[k] + 1;
    /* Q's entries by row (make_plan's triplets come row by row, as numpy's nonzero gives them) */
    P->q_rowptr = calloc((size_t)P->nx + 1, sizeof(int64_t));
    if (!P->q_rowptr) {
        PyErr_NoMemory();
        goto fail;
    }
    for (Py_ssize_t q = 0; q < P->n_q; q++) {
        if (P->q_row[q] < 0 || P->q_row[q] >= P->nx || (q > 0 && P->q_row[q] < P->q_row[q - 1])) {
            PyErr_SetString(PyExc_ValueError, "kernel plan: the tangent basis's entries must come row by row");
            goto fail;
        }
        P->q_rowptr[P->q_row[q] + 1]++;
    }
    for (Py_ssize_t r = 0; r < P->nx; r++) P->q_rowptr[r + 1] += P->q_rowptr[r];
    for (Py_ssize_t g = 1; g < P->n_dgroups; g++)
        if (P->d_targets[g] <= P->d_targets[g - 1]) {
            PyErr_SetString(PyExc_ValueError, "kernel plan: the Jacobian's entries must come in increasing order");
            goto fail;
        }
    P->n_out = 0;
    for (Py_ssize_t k = 0; k < P->n_terms; k++)
        if (P->term_coef[k] + 1 > P->n_out) P->n_out = P->term_coef[k] + 1;
    for (Py_ssize_t k = 0; k < P->n_present; k++)
        if (P->t_present[k] + 1 > P->n_out) P->n_out = P->t_present[k] + 1;
    return cap;
fail:
    Py_DECREF(cap);
    return NULL;
}

#define LANES 8
typedef double v4 __attribute__((vector_size(8 * LANES)));
typedef struct {
    v4 r, i;
} cv;
static inline __attribute__((always_inline)) cv cv_zero(void) { return (cv){{0.0}, {0.0}}; }
static inline __attribute__((always_inline)) cv cv_one(void) {
    cv z = cv_zero();
    for (int l = 0; l < LANES; l++) z.r[l] = 1.0;
    return z;
}
static inline __attribute__((always_inline)) cv cv_add(cv a, cv b) { return (cv){a.r + b.r, a.i + b.i}; }
static inline __attribute__((always_inline)) cv cv_sub(cv a, cv b) { return (cv){a.r - b.r, a.i - b.i}; }
/* (ar + i ai)(br + i bi) = (ar br - ai bi) + i (ar bi + ai br): C's product under -fcx-fortran-rules */
static inline __attribute__((always_inline)) cv cv_mul(cv a, cv b) { return (cv){a.r * b.r - a.i * b.i, a.r * b.i + a.i * b.r}; }
static inline __attribute__((always_inline)) cv cv_scale(cv a, double f) { return (cv){a.r * f, a.i * f}; }
static inline __attribute__((always_inline)) cv cv_gather(const cplx *const *base, Py_ssize_t off) {
    cv z = cv_zero(); /* every lane is set below */
    for (int l = 0; l < LANES; l++) {
        z.r[l] = creal(base[l][off]);
        z.i[l] = cimag(base[l][off]);
    }
    return z;
}


typedef struct {
    Py_buffer b;
    int held;
} Buf;

static int get(PyObject *o, Buf *b, Py_ssize_t itemsize, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, &b->b, flags) < 0) return -1;
    b->held = 1;
    if (b->b.itemsize != itemsize) {
        PyErr_Format(PyExc_TypeError, "kernel: %s has item size %zd, expected %zd", name, b->b.itemsize, itemsize);
        return -1;
    }
    return 0;
}

/* lane masks (all ones / all zeros per lane) and selection, bit for bit */
typedef long long vi __attribute__((vector_size(8 * LANES)));
static inline __attribute__((always_inline)) v4 v_sel(vi m, v4 a, v4 b) { return (v4)(((vi)a & m) | ((vi)b & ~m)); }
static inline __attribute__((always_inline)) cv cv_sel(vi m, cv a, cv b) { return (cv){v_sel(m, a.r, b.r), v_sel(m, a.i, b.i)}; }
static inline __attribute__((always_inline)) v4 v_abs(v4 a) { return (v4)((vi)a & ((vi){0} + 0x7fffffffffffffffLL)); }

/* 1 / z on every lane, the operations of GCC's inline complex division under
 * -fcx-fortran-rules (Smith's method, tree-complex.cc expand_complex_div_wide) for the
 * numerator 1 + 0i, so the same bits as the C expression 1.0 / z */
static inline __attribute__((always_inline)) cv cv_recip(cv z) {
    const v4 zero = {0.0}, one = zero + 1.0;
    vi t = v_abs(z.r) < v_abs(z.i);
    v4 ra = z.r / z.i, da = z.r * ra + z.i; /* |re| < |im| */
    v4 rb = z.i / z.r, db = z.i * rb + z.r;
    v4 tr = v_sel(t, (ra + zero) / da, (zero * rb + one) / db);
    v4 ti = v_sel(t, (zero * ra - one) / da, (zero - rb) / db);
    return (cv){tr, ti};
}

/* Gaussian elimination with partial pivoting (largest |re| + |im|, the first such row, as LAPACK's
 * izamax) on every lane at once: A (n x n) y = B (n x k), row-major, lanes elementwise; each lane
 * swaps its own rows (by selection: a row that no lane takes as its pivot is not touched). ok[l]
 * is cleared where a pivot is zero or not finite. Columns left of the pivot are not swapped:
 * they are never read again. */
static inline __attribute__((always_inline)) void lu_solve_lanes(cv *A, cv *B, Py_ssize_t n, Py_ssize_t k, int *ok) {
    cv invs[64];
    for (Py_ssize_t j = 0; j < n; j++) {
        v4 best = v_abs(A[j * n + j].r) + v_abs(A[j * n + j].i);
        vi piv = (vi){0} + (long long)j;
        for (Py_ssize_t i = j + 1; i < n; i++) {
            v4 m = v_abs(A[i * n + j].r) + v_abs(A[i * n + j].i);
            vi gt = m > best;
            best = v_sel(gt, m, best);
            piv = (piv & ~gt) | (((vi){0} + (long long)i) & gt);
        }
        vi good = (best > 0.0) & (best <= 1.7976931348623157e308);
        unsigned long long rows = 0;
        for (int l = 0; l < LANES; l++) {
            if (!good[l]) ok[l] = 0;
            if (piv[l] != j) rows |= 1ULL << piv[l];
        }
        for (Py_ssize_t i = j + 1; rows && i < n; i++) {
            if (!(rows >> i & 1)) continue;
            vi m = piv == (vi){0} + (long long)i;
            for (Py_ssize_t c = j; c < n; c++) {
                cv a = A[j * n + c], b = A[i * n + c];
                A[j * n + c] = cv_sel(m, b, a);
                A[i * n + c] = cv_sel(m, a, b);
            }
            for (Py_ssize_t c = 0; c < k; c++) {
                cv a = B[j * k + c], b = B[i * k + c];
                B[j * k + c] = cv_sel(m, b, a);
                B[i * k + c] = cv_sel(m, a, b);
            }
        }
        cv inv = invs[j] = cv_recip(A[j * n + j]);
        for (Py_ssize_t i = j + 1; i < n; i++) {
            cv f = cv_mul(A[i * n + j], inv);
            for (Py_ssize_t c = j + 1; c < n; c++) A[i * n + c] = cv_sub(A[i * n + c], cv_mul(f, A[j * n + c]));
            for (Py_ssize_t c = 0; c < k; c++) B[i * k + c] = cv_sub(B[i * k + c], cv_mul(f, B[j * k + c]));
        }
    }
    for (Py_ssize_t j = n - 1; j >= 0; j--) {
        for (Py_ssize_t c = 0; c < k; c++) {
            cv acc = B[j * k + c];
            for (Py_ssize_t i = j + 1; i < n; i++) acc = cv_sub(acc, cv_mul(A[j * n + i], B[i * k + c]));
            B[j * k + c] = cv_mul(acc, invs[j]);
        }
    }
}

/* the workspace of one group of lanes */
typedef struct {
    cv *p, *dp, *den, *dden, *Mp, *dMp, *cf, *dcf, *Mx, *A, *Bm;
} Work;

static size_t work_words(const Plan *P) {
    return (size_t)(2 * P->n_p + 2 * P->p_groups + 2 * P->n_pmono + 2 * P->n_out + P->n_xmono + P->n_eq * P->n +
                    2 * P->n);
}

static Work work_split(const Plan *P, cv *w) {
    Work W;
    W.p = w;
    W.dp = W.p + P->n_p;
    W.den = W.dp + P->n_p;
    W.dden = W.den + P->p_groups;
    W.Mp = W.dden + P->p_groups;
    W.dMp = W.Mp + P->n_pmono;
    W.cf = W.dMp + P->n_pmono;
    W.dcf = W.cf + P->n_out;
    W.Mx = W.dcf + P->n_out;
    W.A = W.Mx + P->n_xmono;
    W.Bm = W.A + P->n_eq * P->n;
    return W;
}

/* The coefficients c(p(s)) and dc/ds of every lane (lane l: parameter position s[l] on the path
 * of its instance, numerators pn[l], denominators pd[l]) into W->cf, W->dcf. */
static inline __attribute__((always_inline)) void coefficients_lanes(const Plan *P, cv s, const cplx *const *pn,
                                                                     const cplx *const *pd, Work *W) {
    const Py_ssize_t np_ = P->n_p;
    cv *p = W->p, *dp = W->dp, *den = W->den, *dden = W->dden, *Mp = W->Mp, *dMp = W->dMp, *cf = W->cf, *dcf = W->dcf;
    /* denominators and parameters along the path (Horner, derivative alongside) */
    for (Py_ssize_t g = 0; g < P->p_groups; g++) {
        cv val = cv_gather(pd, P->d_deg * P->p_groups + g), der = cv_zero();
        for (Py_ssize_t j = P->d_deg - 1; j >= 0; j--) {
            der = cv_add(cv_mul(der, s), val);
            val = cv_add(cv_mul(val, s), cv_gather(pd, j * P->p_groups + g));
        }
        den[g] = val;
        dden[g] = der;
    }
    cv inv[8];
    for (Py_ssize_t g = 0; g < P->p_groups && g < 8; g++) { /* 1 / D per lane: C complex division */
        for (int l = 0; l < LANES; l++) {
            cplx z = 1.0 / (den[g].r[l] + I * den[g].i[l]);
            inv[g].r[l] = creal(z);
            inv[g].i[l] = cimag(z);
        }
    }
    for (Py_ssize_t i = 0; i < np_; i++) {
        cv val = cv_gather(pn, P->p_deg * np_ + i), der = cv_zero();
        for (Py_ssize_t j = P->p_deg - 1; j >= 0; j--) {
            der = cv_add(cv_mul(der, s), val);
            val = cv_add(cv_mul(val, s), cv_gather(pn, j * np_ + i));
        }
        int64_t g = P->p_uses[i];
        p[i] = cv_mul(val, inv[g]);
        dp[i] = cv_mul(cv_sub(der, cv_mul(cv_mul(val, dden[g]), inv[g])), inv[g]);
    }
    /* coefficients: monomials of p, then sums of integer multiples */
    Mp[0] = cv_one();
    dMp[0] = cv_zero();
    for (Py_ssize_t l = 0; l < P->n_plev; l++) {
        int64_t id = P->pl_idx[l], pa = P->pl_parent[l], v = P->pl_var[l];
        if (pa == 0) { /* 1 * p, 0 * p + 1 * dp: exactly p and dp */
            Mp[id] = p[v];
            dMp[id] = dp[v];
            continue;
        }
        dMp[id] = cv_add(cv_mul(dMp[pa], p[v]), cv_mul(Mp[pa], dp[v]));
        Mp[id] = cv_mul(Mp[pa], p[v]);
    }
    if (P->n_present < P->n_out) /* outputs without terms are zero */
        for (Py_ssize_t o = 0; o < P->n_out; o++) cf[o] = dcf[o] = cv_zero();
    for (Py_ssize_t g = 0; g < P->n_present; g++) {
        Py_ssize_t a = P->t_starts[g], b = (g + 1 < P->n_present) ? P->t_starts[g + 1] : P->n_tc;
        cv acc = cv_zero(), dacc = cv_zero();
        for (Py_ssize_t t = a; t < b; t++) {
            acc = cv_add(acc, cv_scale(Mp[P->t_mono[t]], P->t_coef[t]));
            dacc = cv_add(dacc, cv_scale(dMp[P->t_mono[t]], P->t_coef[t]));
        }
        cf[P->t_present[g]] = acc;
        dcf[P->t_present[g]] = dacc;
    }
}

/* With the coefficients W->cf, W->dcf of every lane: H, H_s and A = dH/dX Q at the points Xv
 * (nx coordinates, lanes elementwise), and the solve of A y = b, b = -H (newton) and/or
 * b = -H_s ds; dxv = Q y of the first right-hand side with newton, vvv = Q y of the
 * velocity's. ok[l] on entry: lane l is to be computed; on return: and its pivots and
 * solution are finite. */
static inline __attribute__((always_inline)) void linearized_lanes(const Plan *P, Work *W, const cv *Xv, cv dsv,
                                                                   int newton, int want_v, int *ok, cv *dxv, cv *vvv) {
    const Py_ssize_t nx = P->nx, n = P->n, ne = P->n_eq;
    const int need_h = newton, need_t = (!newton) || want_v;
    const Py_ssize_t k = (newton && want_v) ? 2 : 1;
    const cv *cf = W->cf, *dcf = W->dcf;
    cv *Mx = W->Mx, *A = W->A, *Bm = W->Bm;
    /* monomials of X, H, H_s, the Jacobian */
    Mx[0] = cv_one();
    for (Py_ssize_t l = 0; l < P->n_xlev; l++) {
        int64_t v = P->xl_var[l];
        Mx[P->xl_idx[l]] = (P->xl_parent[l] == 0) ? Xv[v] : cv_mul(Mx[P->xl_parent[l]], Xv[v]);
    }
    /* equation by equation (its coefficients stay in the cache): H_e, (H_s)_e, the right-hand
     * sides, and row e of A = J Q without J: each entry J[e, v] (its terms summed) times row v
     * of Q. The entries come in increasing (e, v), so every A[e, c] sums its products in the
     * order of the product J Q (the entries of J that have no terms would add zeros). */
    Py_ssize_t g = 0;
    for (Py_ssize_t e = 0; e < ne; e++) {
        Py_ssize_t a = P->eq_starts[e], b = (e + 1 < ne) ? P->eq_starts[e + 1] : P->n_terms;
        cv h = cv_zero(), hs = cv_zero();
        for (Py_ssize_t t = a; t < b; t++) {
            cv mx = Mx[P->term_mono[t]];
            if (need_h) h = cv_add(h, cv_mul(cf[P->term_coef[t]], mx));
            if (need_t) hs = cv_add(hs, cv_mul(dcf[P->term_coef[t]], mx));
        }
        if (newton) {
            Bm[e * k] = cv_sub(cv_zero(), h);
            if (want_v) Bm[e * k + 1] = cv_mul(cv_sub(cv_zero(), hs), dsv);
        } else {
            Bm[e * k] = cv_mul(cv_sub(cv_zero(), hs), dsv);
        }
        for (Py_ssize_t c = 0; c < n; c++) A[e * n + c] = cv_zero();
        for (; g < P->n_dgroups && P->d_targets[g] / nx == e; g++) {
            Py_ssize_t ta = P->d_starts[g], tb = (g + 1 < P->n_dgroups) ? P->d_starts[g + 1] : P->n_d;
            cv acc = cv_zero();
            for (Py_ssize_t t = ta; t < tb; t++)
                acc = cv_add(acc, cv_mul(cv_scale(cf[P->d_coef[t]], P->d_factor[t]), Mx[P->d_mono[t]]));
            int64_t v = P->d_targets[g] % nx;
            for (int64_t q = P->q_rowptr[v]; q < P->q_rowptr[v + 1]; q++) {
                cv qv = {(v4){0.0} + creal(P->q_val[q]), (v4){0.0} + cimag(P->q_val[q])};
                A[e * n + P->q_col[q]] = cv_add(A[e * n + P->q_col[q]], cv_mul(acc, qv));
            }
        }
    }
    /* Gaussian elimination (each lane its own pivots), dX = Q y */
    lu_solve_lanes(A, Bm, n, k, ok);
    for (Py_ssize_t j = 0; j < nx; j++) dxv[j] = vvv[j] = cv_zero();
    for (Py_ssize_t q = 0; q < P->n_q; q++) {
        int64_t rw = P->q_row[q], col = P->q_col[q];
        cv qv = cv_zero();
        for (int l = 0; l < LANES; l++) {
            qv.r[l] = creal(P->q_val[q]);
            qv.i[l] = cimag(P->q_val[q]);
        }
        if (newton) {
            dxv[rw] = cv_add(dxv[rw], cv_mul(qv, Bm[col * k]));
            if (want_v) vvv[rw] = cv_add(vvv[rw], cv_mul(qv, Bm[col * k + 1]));
        } else {
            vvv[rw] = cv_add(vvv[rw], cv_mul(qv, Bm[col * k]));
        }
    }
    for (int l = 0; l < LANES; l++)
        for (Py_ssize_t q = 0; ok[l] && q < n * k; q++) ok[l] = isfinite(Bm[q].r[l]) && isfinite(Bm[q].i[l]);
}

/* the rows of solve(); compiled for AVX-512, AVX2 and the baseline (dispatched on the processor):
 * the arithmetic is elementwise IEEE double in every version, without fused multiply-adds, so
 * all give the same bits */
__attribute__((target_clones("avx512f", "avx2", "default"))) static void solve_rows(
    const Plan *P, Py_ssize_t N, const cplx *X, const cplx *S, const cplx *DS, const int64_t *mem, const cplx *PN,
    const cplx *PD, cplx *DX, cplx *V, unsigned char *OK, Py_ssize_t nB_num, Py_ssize_t nB_den, int newton,
    int want_v, cv *work) {
    const Py_ssize_t nx = P->nx, np_ = P->n_p;
    const Py_ssize_t pstride = (P->p_deg + 1) * np_, dstride = (P->d_deg + 1) * P->p_groups;
    Work W = work_split(P, work);
    for (Py_ssize_t r0 = 0; r0 < N; r0 += LANES) {
        Py_ssize_t row[LANES];
        int valid[LANES];
        const cplx *pn[LANES], *pd[LANES], *xr[LANES];
        for (int l = 0; l < LANES; l++) {
            row[l] = (r0 + l < N) ? r0 + l : N - 1;
            int64_t m = mem[row[l]];
            valid[l] = (m >= 0 && m < nB_num && m < nB_den);
            xr[l] = X + row[l] * nx;
            for (Py_ssize_t j = 0; valid[l] && j < nx; j++) valid[l] = isfinite(creal(xr[l][j])) && isfinite(cimag(xr[l][j]));
            if (!valid[l]) m = 0;
            pn[l] = PN + m * pstride;
            pd[l] = PD + m * dstride;
        }
        cv s = cv_zero(), dsv = cv_zero();
        for (int l = 0; l < LANES; l++) {
            s.r[l] = creal(S[row[l]]);
            s.i[l] = cimag(S[row[l]]);
            dsv.r[l] = creal(DS[row[l]]);
            dsv.i[l] = cimag(DS[row[l]]);
        }
        coefficients_lanes(P, s, pn, pd, &W);
        cv Xv[64], dxv[64], vvv[64];
        for (Py_ssize_t v = 0; v < nx; v++)
            for (int q = 0; q < LANES; q++) {
                Xv[v].r[q] = valid[q] ? creal(xr[q][v]) : 0.0;
                Xv[v].i[q] = valid[q] ? cimag(xr[q][v]) : 0.0;
            }
        int ok[LANES];
        for (int l = 0; l < LANES; l++) ok[l] = valid[l];
        linearized_lanes(P, &W, Xv, dsv, newton, want_v, ok, dxv, vvv);
        for (int l = 0; l < LANES && r0 + l < N; l++) {
            Py_ssize_t r = r0 + l;
            int good = ok[l];
            OK[r] = (unsigned char)good;
            cplx *dx = DX + r * nx, *vv = V + r * nx;
            for (Py_ssize_t j = 0; j < nx; j++) {
                dx[j] = good ? dxv[j].r[l] + I * dxv[j].i[l] : NAN;
                vv[j] = good ? vvv[j].r[l] + I * vvv[j].i[l] : NAN;
            }
        }
    }
}

/* solve(plan, X, s, ds, member, pnum, pden, out_dx, out_v, out_ok, newton, want_v)
 *   X (N, nx) complex, s (N,) complex, ds (N,) complex, member (N,) int64,
 *   pnum (B, p_deg + 1, n_p) complex, pden (B, d_deg + 1, p_groups) complex,
 *   out_dx, out_v (N, nx) complex, out_ok (N,) uint8 (bool)
 * newton = 1: dx = -A^-1 H (and, with want_v, v = -A^-1 H_s ds); newton = 0: v only. */
static PyObject *solve(PyObject *self, PyObject *args) {
    PyObject *cap, *oX, *os, *ods, *omem, *onum, *oden, *odx, *ov, *ook;
    int newton, want_v;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOii", &cap, &oX, &os, &ods, &omem, &onum, &oden, &odx, &ov, &ook, &newton,
                          &want_v))
        return NULL;
    Plan *P = (Plan *)PyCapsule_GetPointer(cap, "synthesis.kernels.plan");
    if (!P) return NULL;
    Buf bX = {0}, bs = {0}, bds = {0}, bm = {0}, bn = {0}, bd = {0}, bdx = {0}, bv = {0}, bok = {0};
    PyObject *ret = NULL;
    if (get(oX, &bX, 16, 0, "X") || get(os, &bs, 16, 0, "s") || get(ods, &bds, 16, 0, "ds") ||
        get(omem, &bm, 8, 0, "member") || get(onum, &bn, 16, 0, "numerators") || get(oden, &bd, 16, 0, "denominators") ||
        get(odx, &bdx, 16, 1, "dx") || get(ov, &bv, 16, 1, "v") || get(ook, &bok, 1, 1, "ok"))
        goto done;
    Py_ssize_t N = bs.b.len / 16;
    const Py_ssize_t nx = P->nx, n = P->n, ne = P->n_eq, np_ = P->n_p;
    if (bX.b.len / 16 != N * nx || bm.b.len / 8 != N || bdx.b.len / 16 != N * nx || bv.b.len / 16 != N * nx ||
        bok.b.len != N || bds.b.len / 16 != N) {
        PyErr_SetString(PyExc_ValueError, "kernel: array sizes do not match the number of rows");
        goto done;
    }
    if (ne != n || nx > 64 || P->p_groups > 8) {
        PyErr_SetString(PyExc_ValueError, "kernel: the linearized system must be square, with at most 64 homogeneous "
                                          "coordinates and 8 denominators");
        goto done;
    }
    const cplx *X = (const cplx *)bX.b.buf, *S = (const cplx *)bs.b.buf, *DS = (const cplx *)bds.b.buf;
    const int64_t *mem = (const int64_t *)bm.b.buf;
    const cplx *PN = (const cplx *)bn.b.buf, *PD = (const cplx *)bd.b.buf;
    cplx *DX = (cplx *)bdx.b.buf, *V = (cplx *)bv.b.buf;
    unsigned char *OK = (unsigned char *)bok.b.buf;
    const Py_ssize_t pstride = (P->p_deg + 1) * np_, dstride = (P->d_deg + 1) * P->p_groups;
    const Py_ssize_t nB_num = bn.b.len / 16 / (pstride > 0 ? pstride : 1);
    const Py_ssize_t nB_den = bd.b.len / 16 / (dstride > 0 ? dstride : 1);

    /* LANES rows at a time: every operation of the evaluation is elementwise over the lanes (the
     * same IEEE operations as one row alone; a short last group repeats its last row) */
    size_t words = work_words(P);
    cv *work = aligned_alloc(64, ((words * sizeof(cv) + 63) / 64) * 64);
    if (!work) {
        PyErr_NoMemory();
        goto done;
    }
    Py_BEGIN_ALLOW_THREADS;
    solve_rows(P, N, X, S, DS, mem, PN, PD, DX, V, OK, nB_num, nB_den, newton, want_v, work);
    Py_END_ALLOW_THREADS;
    free(work);
    Py_INCREF(Py_None);
    ret = Py_None;
done:
    {
        Buf *all[] = {&bX, &bs, &bds, &bm, &bn, &bd, &bdx, &bv, &bok};
        for (size_t q = 0; q < sizeof(all) / sizeof(all[0]); q++)
            if (all[q]->held) PyBuffer_Release(&all[q]->b);
    }
    return ret;
}

/* ---- the path tracker (synthesis/homotopy/tracker.py: track, advance, newton) ---- */

typedef struct {
    double tol, target_error, max_first, min_step, max_step;
    int64_t max_newton, max_steps;
} TrackOptions;

enum { T_RUNNING = 0, T_DONE = 1, T_MIN_STEP = 2, T_MAX_STEPS = 3, T_NONFINITE = 4 };

/* max_j |z_j| of every lane (NaN where a coordinate is NaN): |z| = sqrt(re^2 + im^2), and
 * C's hypot where that overflows */
static inline __attribute__((always_inline)) v4 max_abs_lanes(const cv *z, Py_ssize_t nx) {
    v4 m = {0.0};
    for (Py_ssize_t j = 0; j < nx; j++) {
        v4 a = z[j].r * z[j].r + z[j].i * z[j].i;
        for (int l = 0; l < LANES; l++) a[l] = sqrt(a[l]);
        vi take = (a > m) | (a != a);
        m = v_sel(take, a, m);
    }
    for (int l = 0; l < LANES; l++)
        if (isinf(m[l])) {
            double h = 0.0;
            for (Py_ssize_t j = 0; j < nx; j++) {
                double a = hypot(z[j].r[l], z[j].i[l]);
                if (a > h || isnan(a)) h = a;
            }
            m[l] = h;
        }
    return m;
}

/* all ones in the lanes where flag[l] is set */
static inline __attribute__((always_inline)) vi lane_mask(const int *flag) {
    vi m;
    for (int l = 0; l < LANES; l++) m[l] = flag[l] ? -1 : 0;
    return m;
}

/* all ones in the lanes where every coordinate of z is finite */
static inline __attribute__((always_inline)) vi finite_lanes(const cv *z, Py_ssize_t nx) {
    vi m = (vi){0} - 1;
    for (Py_ssize_t j = 0; j < nx; j++) m &= (v_abs(z[j].r) <= 1.7976931348623157e308) & (v_abs(z[j].i) <= 1.7976931348623157e308);
    return m;
}

/* One lane's path: its row, instance pointers and state. */
typedef struct {
    Py_ssize_t row;
    double tau, tau1, step, kappa;
    int64_t steps, rejected;
} Lane;

/* The rows of track(): every path along s = 1 - tau (the tracker's Linear curve, ds/dtau = -1)
 * from tau0 to tau1 with the predictor-corrector of synthesis/homotopy/tracker.py (classical
 * Runge-Kutta, the first stage the velocity of the last Newton iteration; Newton's method with
 * the contraction test and the kappa shortcut; the step from the first correction). LANES paths
 * at a time, each with its own step; a lane whose path ends takes the next row. A row's result
 * depends only on that row. The coefficients at a stage's s are computed once for the lanes'
 * solves there (k2 and k3 share s(tau + h/2), k4 and the Newton iterations s(tau + h)). */
__attribute__((target_clones("avx512f", "avx2", "default"))) static void track_rows(
    const Plan *P, Py_ssize_t N, cplx *X, double *TAU, const double *TAU1, double *STEP, cplx *V, int64_t *STATUS,
    int64_t *STEPS, int64_t *REJ, const int64_t *mem, const cplx *PN, const cplx *PD, Py_ssize_t nB_num,
    Py_ssize_t nB_den, TrackOptions o, cv *work) {
    const Py_ssize_t nx = P->nx, np_ = P->n_p;
    const Py_ssize_t pstride = (P->p_deg + 1) * np_, dstride = (P->d_deg + 1) * P->p_groups;
    Work W = work_split(P, work);
    cv Xs[64], Vs[64], Xt[64], K2[64], K3[64], K4[64], Xn[64], Vn[64], dxv[64], vk[64];
    Lane L[LANES];
    const cplx *pn[LANES], *pd[LANES];
    int active[LANES];
    Py_ssize_t next = 0;
    const cv dsv = {(v4){0.0} - 1.0, (v4){0.0}}; /* ds/dtau = -1 */

    /* load the next running row into lane l (or leave it empty) */
#define LOAD(l)                                                                               \
    do {                                                                                      \
        active[l] = 0;                                                                        \
        while (next < N && STATUS[next] != T_RUNNING) next++;                                 \
        if (next < N) {                                                                       \
            Py_ssize_t r_ = next++;                                                           \
            int64_t m_ = mem[r_];                                                             \
            int ok_ = (m_ >= 0 && m_ < nB_num && m_ < nB_den);                                \
            L[l] = (Lane){r_, TAU[r_], TAU1[r_], STEP[r_], NAN, 0, 0};                        \
            pn[l] = PN + (ok_ ? m_ : 0) * pstride;                                            \
            pd[l] = PD + (ok_ ? m_ : 0) * dstride;                                            \
            for (Py_ssize_t j = 0; j < nx; j++) {                                             \
                Xs[j].r[l] = creal(X[r_ * nx + j]);                                           \
                Xs[j].i[l] = cimag(X[r_ * nx + j]);                                           \
                Vs[j].r[l] = creal(V[r_ * nx + j]);                                           \
                Vs[j].i[l] = cimag(V[r_ * nx + j]);                                           \
            }                                                                                 \
            active[l] = ok_ ? 1 : 2; /* 2: a member out of range: every solve fails */        \
        } else {                                                                              \
            pn[l] = PN;                                                                       \
            pd[l] = PD;                                                                       \
            for (Py_ssize_t j = 0; j < nx; j++) /* this lane only */                          \
                Xs[j].r[l] = Xs[j].i[l] = Vs[j].r[l] = Vs[j].i[l] = 0.0;                      \
        }                                                                                     \
    } while (0)

    for (int l = 0; l < LANES; l++) LOAD(l);
    for (;;) {
        int any = 0;
        for (int l = 0; l < LANES; l++) any |= active[l];
        if (!any) break;
        double h[LANES], tn[LANES];
        int last[LANES];
        v4 hh = {0.0}, half = {0.0};
        cv smid = cv_zero(), sn = cv_zero();
        for (int l = 0; l < LANES; l++) {
            if (!active[l]) continue;
            double remaining = L[l].tau1 - L[l].tau;
            h[l] = L[l].step < remaining ? L[l].step : remaining;
            last[l] = h[l] >= remaining;
            tn[l] = last[l] ? L[l].tau1 : L[l].tau + h[l];
            hh[l] = tn[l] - L[l].tau;
            half[l] = 0.5 * hh[l];
            smid.r[l] = 1.0 - (L[l].tau + half[l]);
            sn.r[l] = 1.0 - tn[l];
        }
        int okp[LANES], ok[LANES];
        /* the predictor: k2, k3 at s(tau + h/2), k4 at s(tau + h) */
        coefficients_lanes(P, smid, pn, pd, &W);
        for (Py_ssize_t j = 0; j < nx; j++) Xt[j] = (cv){Xs[j].r + half * Vs[j].r, Xs[j].i + half * Vs[j].i};
        for (int l = 0; l < LANES; l++) ok[l] = active[l] == 1;
        linearized_lanes(P, &W, Xt, dsv, 0, 0, ok, dxv, K2);
        for (int l = 0; l < LANES; l++) okp[l] = ok[l];
        for (Py_ssize_t j = 0; j < nx; j++) Xt[j] = (cv){Xs[j].r + half * K2[j].r, Xs[j].i + half * K2[j].i};
        for (int l = 0; l < LANES; l++) ok[l] = active[l] == 1;
        linearized_lanes(P, &W, Xt, dsv, 0, 0, ok, dxv, K3);
        for (int l = 0; l < LANES; l++) okp[l] &= ok[l];
        coefficients_lanes(P, sn, pn, pd, &W);
        for (Py_ssize_t j = 0; j < nx; j++) Xt[j] = (cv){Xs[j].r + hh * K3[j].r, Xs[j].i + hh * K3[j].i};
        for (int l = 0; l < LANES; l++) ok[l] = active[l] == 1;
        linearized_lanes(P, &W, Xt, dsv, 0, 0, ok, dxv, K4);
        for (int l = 0; l < LANES; l++) okp[l] &= ok[l];
        v4 sixth = hh / 6.0;
        vi mp = lane_mask(okp);
        for (Py_ssize_t j = 0; j < nx; j++) {
            cv sum = cv_add(cv_add(cv_add(Vs[j], cv_scale(K2[j], 2.0)), cv_scale(K3[j], 2.0)), K4[j]);
            Xn[j] = cv_sel(mp, (cv){Xs[j].r + sixth * sum.r, Xs[j].i + sixth * sum.i}, Xs[j]);
        }
        /* the corrector: Newton's method at s(tau + h), the velocity from its last Jacobian */
        int live[LANES], conv[LANES];
        double first[LANES], prev[LANES];
        for (int l = 0; l < LANES; l++) {
            live[l] = active[l] != 0;
            conv[l] = 0;
            first[l] = prev[l] = INFINITY;
        }
        for (Py_ssize_t j = 0; j < nx; j++) Vn[j] = cv_zero();
        for (int64_t it = 0; it < o.max_newton; it++) {
            int nl = 0;
            for (int l = 0; l < LANES; l++) nl += live[l];
            if (!nl) break;
            vi fin = finite_lanes(Xn, nx);
            for (int l = 0; l < LANES; l++) ok[l] = live[l] && active[l] == 1 && fin[l];
            vi mo = lane_mask(ok);
            for (Py_ssize_t j = 0; j < nx; j++) Xt[j] = cv_sel(mo, Xn[j], cv_zero()); /* others evaluated at 0 */
            linearized_lanes(P, &W, Xt, dsv, 1, 1, ok, dxv, vk);
            v4 ndx = max_abs_lanes(dxv, nx), nxn = max_abs_lanes(Xn, nx);
            int upd[LANES], done_[LANES];
            for (int l = 0; l < LANES; l++) upd[l] = live[l] && ok[l];
            vi mu = lane_mask(upd);
            for (Py_ssize_t j = 0; j < nx; j++) Xn[j] = cv_sel(mu, cv_add(Xn[j], dxv[j]), Xn[j]);
            for (int l = 0; l < LANES; l++) {
                done_[l] = 0;
                if (!live[l]) continue;
                double dn = ok[l] ? ndx[l] / (1.0 + nxn[l]) : INFINITY;
                double left;
                int contracting;
                if (it == 0) {
                    first[l] = dn;
                    left = dn;
                    if (isfinite(L[l].kappa) && dn < 1e-3) {
                        double b = 16.0 * L[l].kappa * dn * dn;
                        left = dn < b ? dn : b;
                    }
                    contracting = 1;
                } else {
                    double theta = dn / prev[l];
                    contracting = theta <= 0.5;
                    left = dn * theta / (1.0 - (theta < 0.5 ? theta : 0.5));
                    if (it == 1 && ok[l] && prev[l] > 0 && isfinite(prev[l])) L[l].kappa = dn / (prev[l] * prev[l]);
                }
                prev[l] = dn;
                int done = ok[l] && (left < o.tol) && contracting;
                if (done) conv[l] = done_[l] = 1;
                live[l] = !done && ok[l] && contracting;
            }
            vi md = lane_mask(done_);
            for (Py_ssize_t j = 0; j < nx; j++) Vn[j] = cv_sel(md, vk[j], Vn[j]);
        }
        /* accept or reject, the next step */
        vi fin = finite_lanes(Xn, nx);
        int acc[LANES];
        for (int l = 0; l < LANES; l++) acc[l] = active[l] && okp[l] && conv[l] && (first[l] <= o.max_first) && fin[l];
        vi ma = lane_mask(acc);
        for (Py_ssize_t j = 0; j < nx; j++) {
            Xs[j] = cv_sel(ma, Xn[j], Xs[j]);
            Vs[j] = cv_sel(ma, Vn[j], Vs[j]);
        }
        for (int l = 0; l < LANES; l++) {
            if (!active[l]) continue;
            int accept = acc[l];
            double err = isfinite(first[l]) ? first[l] : 1e300;
            double factor = 0.9 * pow(o.target_error / (err > 1e-300 ? err : 1e-300), 0.2);
            factor = factor < 0.25 ? 0.25 : (factor > 4.0 ? 4.0 : factor);
            double ns = accept ? (L[l].step > h[l] ? L[l].step : h[l]) * factor : h[l] * (factor < 0.5 ? factor : 0.5);
            ns = ns < o.max_step ? ns : o.max_step;
            if (accept) L[l].tau = tn[l];
            else L[l].rejected++;
            L[l].step = ns;
            L[l].steps++;
            int64_t status = T_RUNNING;
            if (accept && last[l]) status = T_DONE;
            else if (L[l].steps >= o.max_steps) status = T_MAX_STEPS;
            else if (L[l].step < o.min_step) status = T_MIN_STEP;
            if (status != T_RUNNING) {
                Py_ssize_t r = L[l].row;
                for (Py_ssize_t j = 0; j < nx; j++) {
                    X[r * nx + j] = Xs[j].r[l] + I * Xs[j].i[l];
                    V[r * nx + j] = Vs[j].r[l] + I * Vs[j].i[l];
                }
                TAU[r] = L[l].tau;
                STEP[r] = L[l].step;
                STEPS[r] = L[l].steps;
                REJ[r] = L[l].rejected;
                STATUS[r] = status;
                LOAD(l);
            }
        }
    }
#undef LOAD
}

/* track(plan, X, tau, tau1, step, v, status, steps, rejected, member, pnum, pden,
 *       tol, target_error, max_first_correction, min_step, max_step, max_newton, max_steps)
 *   X, v (N, nx) complex: the start points and their velocities, overwritten by the end points
 *   and the velocities there; tau, step (N,) float: overwritten; tau1 (N,) float; status (N,)
 *   int64: rows not 0 (running) are left as they are, the others get the tracker's status;
 *   steps, rejected (N,) int64: written for the tracked rows. */
static PyObject *track(PyObject *self, PyObject *args) {
    PyObject *cap, *oX, *ot, *ot1, *ost, *ov, *ostat, *osteps, *orej, *omem, *onum, *oden;
    TrackOptions o;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOOdddddLL", &cap, &oX, &ot, &ot1, &ost, &ov, &ostat, &osteps, &orej, &omem,
                          &onum, &oden, &o.tol, &o.target_error, &o.max_first, &o.min_step, &o.max_step, &o.max_newton,
                          &o.max_steps))
        return NULL;
    Plan *P = (Plan *)PyCapsule_GetPointer(cap, "synthesis.kernels.plan");
    if (!P) return NULL;
    Buf bX = {0}, bt = {0}, bt1 = {0}, bst = {0}, bv = {0}, bstat = {0}, bsteps = {0}, brej = {0}, bm = {0}, bn = {0},
        bd = {0};
    PyObject *ret = NULL;
    if (get(oX, &bX, 16, 1, "X") || get(ot, &bt, 8, 1, "tau") || get(ot1, &bt1, 8, 0, "tau1") ||
        get(ost, &bst, 8, 1, "step") || get(ov, &bv, 16, 1, "v") || get(ostat, &bstat, 8, 1, "status") ||
        get(osteps, &bsteps, 8, 1, "steps") || get(orej, &brej, 8, 1, "rejected") || get(omem, &bm, 8, 0, "member") ||
        get(onum, &bn, 16, 0, "numerators") || get(oden, &bd, 16, 0, "denominators"))
        goto done;
    Py_ssize_t N = bt.b.len / 8;
    const Py_ssize_t nx = P->nx, np_ = P->n_p;
    if (bX.b.len / 16 != N * nx || bv.b.len / 16 != N * nx || bt1.b.len / 8 != N || bst.b.len / 8 != N ||
        bstat.b.len / 8 != N || bsteps.b.len / 8 != N || brej.b.len / 8 != N || bm.b.len / 8 != N) {
        PyErr_SetString(PyExc_ValueError, "kernel: array sizes do not match the number of rows");
        goto done;
    }
    if (P->n_eq != P->n || nx > 64 || P->p_groups > 8) {
        PyErr_SetString(PyExc_ValueError, "kernel: the linearized system must be square, with at most 64 homogeneous "
                                          "coordinates and 8 denominators");
        goto done;
    }
    const Py_ssize_t pstride = (P->p_deg + 1) * np_, dstride = (P->d_deg + 1) * P->p_groups;
    const Py_ssize_t nB_num = bn.b.len / 16 / (pstride > 0 ? pstride : 1);
    const Py_ssize_t nB_den = bd.b.len / 16 / (dstride > 0 ? dstride : 1);
    cv *work = aligned_alloc(64, ((work_words(P) * sizeof(cv) + 63) / 64) * 64);
    if (!work) {
        PyErr_NoMemory();
        goto done;
    }
    Py_BEGIN_ALLOW_THREADS;
    track_rows(P, N, (cplx *)bX.b.buf, (double *)bt.b.buf, (const double *)bt1.b.buf, (double *)bst.b.buf,
               (cplx *)bv.b.buf, (int64_t *)bstat.b.buf, (int64_t *)bsteps.b.buf, (int64_t *)brej.b.buf,
               (const int64_t *)bm.b.buf, (const cplx *)bn.b.buf, (const cplx *)bd.b.buf, nB_num, nB_den, o, work);
    Py_END_ALLOW_THREADS;
    free(work);
    Py_INCREF(Py_None);
    ret = Py_None;
done:
    {
        Buf *all[] = {&bX, &bt, &bt1, &bst, &bv, &bstat, &bsteps, &brej, &bm, &bn, &bd};
        for (size_t q = 0; q < sizeof(all) / sizeof(all[0]); q++)
            if (all[q]->held) PyBuffer_Release(&all[q]->b);
    }
    return ret;
}

static PyMethodDef methods[] = {
    {"make_plan", make_plan, METH_VARARGS, "Copy the index arrays of a batched parameter homotopy into a plan."},
    {"solve", solve, METH_VARARGS, "Evaluate and solve the linearized homotopy at every row (see the module source)."},
    {"track", track, METH_VARARGS, "Track every row's path along s = 1 - tau (see the source)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels",
                                    "Compiled inner loop of the batched parameter homotopy.", -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }
