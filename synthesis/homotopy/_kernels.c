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
} Plan;

static void plan_free(PyObject *cap) {
    Plan *P = (Plan *)PyCapsule_GetPointer(cap, "synthesis.kernels.plan");
    if (!P) return;
    void **fields[] = {(void **)&P->p_uses, (void **)&P->pl_idx, (void **)&P->pl_parent, (void **)&P->pl_var,
                       (void **)&P->t_mono, (void **)&P->t_coef, (void **)&P->t_starts, (void **)&P->t_present,
                       (void **)&P->xl_idx, (void **)&P->xl_parent, (void **)&P->xl_var, (void **)&P->term_coef,
                       (void **)&P->term_mono, (void **)&P->eq_starts, (void **)&P->d_coef, (void **)&P->d_factor,
                       (void **)&P->d_mono, (void **)&P->d_starts, (void **)&P->d_targets, (void **)&P->q_row,
                       (void **)&P->q_col, (void **)&P->q_val};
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

static inline double cabs1(cplx z) { return fabs(creal(z)) + fabs(cimag(z)); }

/* solve A y = B in place (A n x n row-major, B n x k row-major); 0 when singular */
static int lu_solve(cplx *A, cplx *B, Py_ssize_t n, Py_ssize_t k) {
    for (Py_ssize_t j = 0; j < n; j++) {
        Py_ssize_t piv = j;
        double best = cabs1(A[j * n + j]);
        for (Py_ssize_t i = j + 1; i < n; i++) {
            double a = cabs1(A[i * n + j]);
            if (a > best) {
                best = a;
                piv = i;
            }
        }
        if (!(best > 0.0) || !isfinite(best)) return 0;
        if (piv != j) {
            for (Py_ssize_t c = 0; c < n; c++) {
                cplx t = A[j * n + c];
                A[j * n + c] = A[piv * n + c];
                A[piv * n + c] = t;
            }
            for (Py_ssize_t c = 0; c < k; c++) {
                cplx t = B[j * k + c];
                B[j * k + c] = B[piv * k + c];
                B[piv * k + c] = t;
            }
        }
        cplx inv = 1.0 / A[j * n + j];
        for (Py_ssize_t i = j + 1; i < n; i++) {
            cplx f = A[i * n + j] * inv;
            if (f == 0.0) continue;
            for (Py_ssize_t c = j + 1; c < n; c++) A[i * n + c] -= f * A[j * n + c];
            for (Py_ssize_t c = 0; c < k; c++) B[i * k + c] -= f * B[j * k + c];
        }
    }
    for (Py_ssize_t j = n - 1; j >= 0; j--) {
        cplx inv = 1.0 / A[j * n + j];
        for (Py_ssize_t c = 0; c < k; c++) {
            cplx acc = B[j * k + c];
            for (Py_ssize_t i = j + 1; i < n; i++) acc -= A[j * n + i] * B[i * k + c];
            B[j * k + c] = acc * inv;
        }
    }
    return 1;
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
    if (ne != n) {
        PyErr_SetString(PyExc_ValueError, "kernel: the linearized system must be square");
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
    const int need_h = newton, need_t = (!newton) || want_v;
    const Py_ssize_t k = (newton && want_v) ? 2 : 1;

    size_t words = (size_t)(2 * np_ + 2 * P->p_groups + 2 * P->n_pmono + 2 * P->n_out + P->n_xmono + 2 * ne +
                            ne * nx + ne * n + n * k);
    cplx *work = malloc(words * sizeof(cplx));
    if (!work) {
        PyErr_NoMemory();
        goto done;
    }
    Py_BEGIN_ALLOW_THREADS;
    cplx *p = work, *dp = p + np_, *den = dp + np_, *dden = den + P->p_groups;
    cplx *Mp = dden + P->p_groups, *dMp = Mp + P->n_pmono, *cf = dMp + P->n_pmono, *dcf = cf + P->n_out;
    cplx *Mx = dcf + P->n_out, *H = Mx + P->n_xmono, *Hs = H + ne, *J = Hs + ne, *A = J + ne * nx, *Bv = A + ne * n;
    for (Py_ssize_t r = 0; r < N; r++) {
        const cplx s = S[r];
        const cplx *x = X + r * nx;
        int64_t m = mem[r];
        int ok = (m >= 0 && m < nB_num && m < nB_den);
        for (Py_ssize_t j = 0; ok && j < nx; j++) ok = isfinite(creal(x[j])) && isfinite(cimag(x[j]));
        if (!ok) {
            OK[r] = 0;
            for (Py_ssize_t j = 0; j < nx; j++) DX[r * nx + j] = V[r * nx + j] = NAN;
            continue;
        }
        /* denominators and parameters along the path (Horner, derivative alongside) */
        const cplx *pn = PN + m * pstride, *pd = PD + m * dstride;
        for (Py_ssize_t g = 0; g < P->p_groups; g++) {
            cplx val = pd[P->d_deg * P->p_groups + g], der = 0.0;
            for (Py_ssize_t j = P->d_deg - 1; j >= 0; j--) {
                der = der * s + val;
                val = val * s + pd[j * P->p_groups + g];
            }
            den[g] = val;
            dden[g] = der;
        }
        for (Py_ssize_t i = 0; i < np_; i++) {
            cplx val = pn[P->p_deg * np_ + i], der = 0.0;
            for (Py_ssize_t j = P->p_deg - 1; j >= 0; j--) {
                der = der * s + val;
                val = val * s + pn[j * np_ + i];
            }
            int64_t g = P->p_uses[i];
            cplx inv = 1.0 / den[g];
            p[i] = val * inv;
            dp[i] = (der - val * dden[g] * inv) * inv;
        }
        /* coefficients: monomials of p, then sums of integer multiples */
        Mp[0] = 1.0;
        dMp[0] = 0.0;
        for (Py_ssize_t l = 0; l < P->n_plev; l++) {
            int64_t id = P->pl_idx[l], pa = P->pl_parent[l], v = P->pl_var[l];
            dMp[id] = dMp[pa] * p[v] + Mp[pa] * dp[v];
            Mp[id] = Mp[pa] * p[v];
        }
        for (Py_ssize_t o = 0; o < P->n_out; o++) cf[o] = dcf[o] = 0.0;
        for (Py_ssize_t g = 0; g < P->n_present; g++) {
            Py_ssize_t a = P->t_starts[g], b = (g + 1 < P->n_present) ? P->t_starts[g + 1] : P->n_tc;
            cplx acc = 0.0, dacc = 0.0;
            for (Py_ssize_t t = a; t < b; t++) {
                acc += Mp[P->t_mono[t]] * P->t_coef[t];
                dacc += dMp[P->t_mono[t]] * P->t_coef[t];
            }
            cf[P->t_present[g]] = acc;
            dcf[P->t_present[g]] = dacc;
        }
        /* monomials of X, H, H_s, the Jacobian */
        Mx[0] = 1.0;
        for (Py_ssize_t l = 0; l < P->n_xlev; l++) Mx[P->xl_idx[l]] = Mx[P->xl_parent[l]] * x[P->xl_var[l]];
        for (Py_ssize_t e = 0; e < ne; e++) {
            Py_ssize_t a = P->eq_starts[e], b = (e + 1 < ne) ? P->eq_starts[e + 1] : P->n_terms;
            cplx h = 0.0, hs = 0.0;
            for (Py_ssize_t t = a; t < b; t++) {
                cplx mx = Mx[P->term_mono[t]];
                if (need_h) h += cf[P->term_coef[t]] * mx;
                if (need_t) hs += dcf[P->term_coef[t]] * mx;
            }
            H[e] = h;
            Hs[e] = hs;
        }
        for (Py_ssize_t q = 0; q < ne * nx; q++) J[q] = 0.0;
        for (Py_ssize_t g = 0; g < P->n_dgroups; g++) {
            Py_ssize_t a = P->d_starts[g], b = (g + 1 < P->n_dgroups) ? P->d_starts[g + 1] : P->n_d;
            cplx acc = 0.0;
            for (Py_ssize_t t = a; t < b; t++) acc += cf[P->d_coef[t]] * P->d_factor[t] * Mx[P->d_mono[t]];
            J[P->d_targets[g]] = acc;
        }
        /* A = J Q, right-hand sides */
        for (Py_ssize_t q = 0; q < ne * n; q++) A[q] = 0.0;
        for (Py_ssize_t q = 0; q < P->n_q; q++) {
            int64_t row = P->q_row[q], col = P->q_col[q];
            cplx qv = P->q_val[q];
            for (Py_ssize_t e = 0; e < ne; e++) A[e * n + col] += J[e * nx + row] * qv;
        }
        const cplx dsr = DS[r];
        for (Py_ssize_t e = 0; e < ne; e++) {
            if (newton) {
                Bv[e * k] = -H[e];
                if (want_v) Bv[e * k + 1] = -Hs[e] * dsr;
            } else {
                Bv[e * k] = -Hs[e] * dsr;
            }
        }
        ok = lu_solve(A, Bv, n, k);
        for (Py_ssize_t q = 0; ok && q < n * k; q++) ok = isfinite(creal(Bv[q])) && isfinite(cimag(Bv[q]));
        OK[r] = (unsigned char)ok;
        cplx *dx = DX + r * nx, *vv = V + r * nx;
        for (Py_ssize_t j = 0; j < nx; j++) dx[j] = vv[j] = ok ? 0.0 : NAN;
        if (!ok) continue;
        for (Py_ssize_t q = 0; q < P->n_q; q++) {
            int64_t row = P->q_row[q], col = P->q_col[q];
            cplx qv = P->q_val[q];
            if (newton) {
                dx[row] += qv * Bv[col * k];
                if (want_v) vv[row] += qv * Bv[col * k + 1];
            } else {
                vv[row] += qv * Bv[col * k];
            }
        }
    }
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

/* ---- double-double residuals (synthesis/homotopy/extended.py, operation for operation) ---- */
typedef struct {
    double rh, rl, ih, il;
} cdd;

static const double SPLIT = 134217729.0; /* 2^27 + 1 */

static inline void two_sum(double a, double b, double *s, double *e) {
    double ss = a + b, bb = ss - a;
    *s = ss;
    *e = (a - (ss - bb)) + (b - bb);
}
static inline void quick_two_sum(double a, double b, double *s, double *e) {
    double ss = a + b;
    *s = ss;
    *e = b - (ss - a);
}
static inline void split(double a, double *hi, double *lo) {
    double t = SPLIT * a;
    double h = t - (t - a);
    *hi = h;
    *lo = a - h;
}
static inline void two_prod(double a, double b, double *p, double *e) {
    double pp = a * b, ah, al, bh, bl;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    *p = pp;
    *e = ((ah * bh - pp) + ah * bl + al * bh) + al * bl;
}
static inline void dd_add(double ah, double al, double bh, double bl, double *h, double *l) {
    double s, e, t, f;
    two_sum(ah, bh, &s, &e);
    two_sum(al, bl, &t, &f);
    quick_two_sum(s, e + t, &s, &e);
    quick_two_sum(s, e + f, h, l);
}
static inline void dd_mul(double ah, double al, double bh, double bl, double *h, double *l) {
    double p, e;
    two_prod(ah, bh, &p, &e);
    quick_two_sum(p, e + (ah * bl + al * bh), h, l);
}
static inline cdd cdd_add(cdd a, cdd b) {
    cdd r;
    dd_add(a.rh, a.rl, b.rh, b.rl, &r.rh, &r.rl);
    dd_add(a.ih, a.il, b.ih, b.il, &r.ih, &r.il);
    return r;
}
static inline cdd cdd_mul(cdd a, cdd b) {
    double p1h, p1l, p2h, p2l, p3h, p3l, p4h, p4l;
    cdd r;
    dd_mul(a.rh, a.rl, b.rh, b.rl, &p1h, &p1l);
    dd_mul(a.ih, a.il, b.ih, b.il, &p2h, &p2l);
    dd_mul(a.rh, a.rl, b.ih, b.il, &p3h, &p3l);
    dd_mul(a.ih, a.il, b.rh, b.rl, &p4h, &p4l);
    dd_add(p1h, p1l, -p2h, -p2l, &r.rh, &r.rl);
    dd_add(p3h, p3l, p4h, p4l, &r.ih, &r.il);
    return r;
}

/* dd_residual(l_idx, l_parent, l_var, term_mono, eq_starts, n_mono, x (4: N x n), coef (4: R x K), rows (N,),
 *             out (4: N x n_eq))
 * F_e(x) = sum over the terms of equation e of coef[rows[i], t] * x^{e_t}, in complex double-double: the
 * monomials along the monomial tree (one cdd_mul each), then the terms added in order to a zero sum, as
 * extended._monomials_cdd and extended._padded_sums do. coef is in sorted-term order. */
static PyObject *dd_residual(PyObject *self, PyObject *args) {
    PyObject *ob[18];
    Py_ssize_t n_mono;
    if (!PyArg_ParseTuple(args, "OOOOOnOOOOOOOOOOOOO", &ob[0], &ob[1], &ob[2], &ob[3], &ob[4], &n_mono, &ob[5], &ob[6],
                          &ob[7], &ob[8], &ob[9], &ob[10], &ob[11], &ob[12], &ob[13], &ob[14], &ob[15], &ob[16],
                          &ob[17]))
        return NULL;
    Buf b[18];
    memset(b, 0, sizeof(b));
    PyObject *ret = NULL;
    for (int q = 0; q < 18; q++)
        if (get(ob[q], &b[q], 8, q >= 14, "an array")) goto out;
    {
        const int64_t *lidx = b[0].b.buf, *lpar = b[1].b.buf, *lvar = b[2].b.buf, *tmono = b[3].b.buf,
                      *eqs = b[4].b.buf, *rows = b[13].b.buf;
        const Py_ssize_t n_lev = b[0].b.len / 8, n_terms = b[3].b.len / 8, n_eq = b[4].b.len / 8;
        const Py_ssize_t N = b[13].b.len / 8;
        if (N == 0) goto ok;
        const Py_ssize_t n = b[5].b.len / 8 / N;
        const Py_ssize_t K = n_terms, R = b[9].b.len / 8 / (K > 0 ? K : 1);
        const double *x[4] = {b[5].b.buf, b[6].b.buf, b[7].b.buf, b[8].b.buf};
        const double *c[4] = {b[9].b.buf, b[10].b.buf, b[11].b.buf, b[12].b.buf};
        double *o[4] = {b[14].b.buf, b[15].b.buf, b[16].b.buf, b[17].b.buf};
        for (int q = 0; q < 4; q++)
            if (b[14 + q].b.len / 8 != N * n_eq || b[5 + q].b.len / 8 != N * n || b[9 + q].b.len / 8 != R * K) {
                PyErr_SetString(PyExc_ValueError, "dd_residual: array sizes do not match");
                goto out;
            }
        cdd *M = malloc((size_t)(n_mono > 0 ? n_mono : 1) * sizeof(cdd));
        if (!M) {
            PyErr_NoMemory();
            goto out;
        }
        int bad = 0;
        Py_BEGIN_ALLOW_THREADS;
        for (Py_ssize_t i = 0; i < N; i++) {
            int64_t rr = rows[i];
            if (rr < 0 || rr >= R) {
                bad = 1;
                break;
            }
            M[0] = (cdd){1.0, 0.0, 0.0, 0.0};
            for (Py_ssize_t l = 0; l < n_lev; l++) {
                int64_t v = lvar[l];
                cdd xv = {x[0][i * n + v], x[1][i * n + v], x[2][i * n + v], x[3][i * n + v]};
                M[lidx[l]] = cdd_mul(M[lpar[l]], xv);
            }
            for (Py_ssize_t e = 0; e < n_eq; e++) {
                Py_ssize_t a = eqs[e], z = (e + 1 < n_eq) ? eqs[e + 1] : n_terms;
                cdd acc = {0.0, 0.0, 0.0, 0.0};
                for (Py_ssize_t t = a; t < z; t++) {
                    cdd ct = {c[0][rr * K + t], c[1][rr * K + t], c[2][rr * K + t], c[3][rr * K + t]};
                    acc = cdd_add(acc, cdd_mul(M[tmono[t]], ct));
                }
                o[0][i * n_eq + e] = acc.rh;
                o[1][i * n_eq + e] = acc.rl;
                o[2][i * n_eq + e] = acc.ih;
                o[3][i * n_eq + e] = acc.il;
            }
        }
        Py_END_ALLOW_THREADS;
        free(M);
        if (bad) {
            PyErr_SetString(PyExc_IndexError, "dd_residual: a row index is out of range");
            goto out;
        }
    }
ok:
    Py_INCREF(Py_None);
    ret = Py_None;
out:
    for (int q = 0; q < 18; q++)
        if (b[q].held) PyBuffer_Release(&b[q].b);
    return ret;
}

static PyMethodDef methods[] = {
    {"dd_residual", dd_residual, METH_VARARGS, "Residuals of a system in complex double-double (see the source)."},
    {"make_plan", make_plan, METH_VARARGS, "Copy the index arrays of a batched parameter homotopy into a plan."},
    {"solve", solve, METH_VARARGS, "Evaluate and solve the linearized homotopy at every row (see the module source)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels",
                                    "Compiled inner loop of the batched parameter homotopy.", -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }
