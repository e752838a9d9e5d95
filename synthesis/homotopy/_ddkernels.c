/* Double-double residuals of polynomial systems, LANES points at a time (synthesis.homotopy.kernels).
 *
 * dd_residual() computes what extended._dd_sums computes in numpy:
 *
 *   F_e(x_i) = sum over the terms t of equation e of coef[rows[i], t] * x_i^{e_t}
 *
 * in complex double-double, the monomials along the monomial tree (one complex double-double
 * product each), then the terms added in order to a zero sum. The double-double algorithms are
 * those of extended.py (Dekker's two_prod with Veltkamp's splitting, Knuth's two_sum, Hida, Li &
 * Bailey's sloppy product and accurate sum), operation for operation in the same order; only the
 * layout differs: LANES points go through together, each in its own lane of a vector
 * (GCC's vector extensions; on x86-64 the function is compiled for AVX-512, AVX2 and the baseline
 * and the processor's best is chosen at load time). Each lane does plain IEEE double arithmetic
 * (no contraction into fused multiply-adds, no fast-math), so every lane gives the bits of the
 * scalar code: a point's result does not depend on the points beside it. A block short of LANES
 * points fills its idle lanes with copies of its last point and discards their results.
 *
 * jacobian() computes what System.jacobian_terms computes in numpy: dF/dx in double
 * at points x with per-row coefficients, the monomials along the tree and each differentiated term
 * (coef x exponent) x monomial summed in order per Jacobian entry, in the complex arithmetic of
 * _kernels.c (GCC's under -fcx-fortran-rules: (ar + i ai)(br + i bi) = (ar br - ai bi) + i (ar bi + ai br),
 * a complex times a real d = ar d + i ai d), LANES points at a time in the same way.
 *
 * The interface is the buffer protocol only (no numpy headers): C-contiguous arrays of int64 and
 * float64, checked by item size.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define LANES 8
#pragma GCC diagnostic ignored "-Wpsabi" /* the vector arguments of the inlined helpers never cross an ABI boundary */
typedef double vd __attribute__((vector_size(8 * LANES)));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define CLONES
#endif
#define INLINE static inline __attribute__((always_inline))

/* a complex double-double on every lane: re = rh + rl, im = ih + il */
typedef struct {
    vd rh, rl, ih, il;
} cddv;

INLINE void two_sum(vd a, vd b, vd *s, vd *e) {
    vd ss = a + b, bb = ss - a;
    *s = ss;
    *e = (a - (ss - bb)) + (b - bb);
}
INLINE void quick_two_sum(vd a, vd b, vd *s, vd *e) {
    vd ss = a + b;
    *s = ss;
    *e = b - (ss - a);
}
INLINE void split(vd a, vd *hi, vd *lo) {
    const vd SPLIT = (vd){0} + 134217729.0; /* 2^27 + 1, Veltkamp's constant */
    vd t = SPLIT * a;
    vd h = t - (t - a);
    *hi = h;
    *lo = a - h;
}
INLINE void two_prod(vd a, vd b, vd *p, vd *e) {
    vd pp = a * b, ah, al, bh, bl;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    *p = pp;
    *e = ((ah * bh - pp) + ah * bl + al * bh) + al * bl;
}
INLINE void dd_add(vd ah, vd al, vd bh, vd bl, vd *h, vd *l) {
    vd s, e, t, f;
    two_sum(ah, bh, &s, &e);
    two_sum(al, bl, &t, &f);
    quick_two_sum(s, e + t, &s, &e);
    quick_two_sum(s, e + f, h, l);
}
INLINE void dd_mul(vd ah, vd al, vd bh, vd bl, vd *h, vd *l) {
    vd p, e;
    two_prod(ah, bh, &p, &e);
    quick_two_sum(p, e + (ah * bl + al * bh), h, l);
}
INLINE cddv cdd_add(cddv a, cddv b) {
    cddv r;
    dd_add(a.rh, a.rl, b.rh, b.rl, &r.rh, &r.rl);
    dd_add(a.ih, a.il, b.ih, b.il, &r.ih, &r.il);
    return r;
}
/* (ar + i ai)(br + i bi) = (ar br - ai bi) + i (ar bi + ai br), each part in double-double */
INLINE cddv cdd_mul(cddv a, cddv b) {
    vd p1h, p1l, p2h, p2l, p3h, p3l, p4h, p4l;
    cddv r;
    dd_mul(a.rh, a.rl, b.rh, b.rl, &p1h, &p1l);
    dd_mul(a.ih, a.il, b.ih, b.il, &p2h, &p2l);
    dd_mul(a.rh, a.rl, b.ih, b.il, &p3h, &p3l);
    dd_mul(a.ih, a.il, b.rh, b.rl, &p4h, &p4l);
    dd_add(p1h, p1l, -p2h, -p2l, &r.rh, &r.rl);
    dd_add(p3h, p3l, p4h, p4l, &r.ih, &r.il);
    return r;
}

/* complex doubles on every lane, the products of GCC's -fcx-fortran-rules */
typedef struct {
    vd r, i;
} cv;
INLINE cv cv_mul(cv a, cv b) { return (cv){a.r * b.r - a.i * b.i, a.r * b.i + a.i * b.r}; }

/* v[j] = base[off[j]] on every lane */
INLINE vd gather(const double *base, const Py_ssize_t *off) {
    double a[LANES];
    for (int j = 0; j < LANES; j++) a[j] = base[off[j]];
    vd v;
    memcpy(&v, a, sizeof v);
    return v;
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
        PyErr_Format(PyExc_TypeError, "_ddkernels: %s has item size %zd, expected %zd", name, b->b.itemsize, itemsize);
        return -1;
    }
    return 0;
}

/* Whether an entry of the monomial tree (index, parent, variable of each level) is out of range. */
static int tree_out_of_range(const int64_t *lidx, const int64_t *lpar, const int64_t *lvar, Py_ssize_t n_lev,
                             Py_ssize_t n_mono, Py_ssize_t n) {
    for (Py_ssize_t l = 0; l < n_lev; l++)
        if (lidx[l] < 0 || lidx[l] >= n_mono || lpar[l] < 0 || lpar[l] >= n_mono || lvar[l] < 0 || lvar[l] >= n) return 1;
    return 0;
}

/* Release the buffers held of b[0 .. n - 1]; return ret. */
static PyObject *release(Buf *b, int n, PyObject *ret) {
    for (int q = 0; q < n; q++)
        if (b[q].held) PyBuffer_Release(&b[q].b);
    return ret;
}

/* A 64-byte aligned workspace of n items (at least one), or NULL with MemoryError set. */
static void *workspace(Py_ssize_t n, size_t item) {
    void *w = aligned_alloc(64, (size_t)(n > 0 ? n : 1) * item);
    if (!w) PyErr_NoMemory();
    return w;
}

/* The residuals of the points i0 .. i0 + LANES - 1 (the last point repeated past N); M: workspace of n_mono. */
CLONES static void residual_block(Py_ssize_t i0, Py_ssize_t N, Py_ssize_t n, Py_ssize_t K, Py_ssize_t n_lev,
                                  const int64_t *lidx, const int64_t *lpar, const int64_t *lvar, Py_ssize_t n_eq,
                                  const int64_t *eqs, Py_ssize_t n_terms, const int64_t *tmono, const int64_t *rows,
                                  const double *const *x, const double *const *c, double *const *o, cddv *M) {
    Py_ssize_t pt[LANES], rr[LANES];
    for (int j = 0; j < LANES; j++) {
        pt[j] = (i0 + j < N) ? i0 + j : N - 1;
        rr[j] = rows[pt[j]] * K;
    }
    const vd zero = {0.0};
    M[0] = (cddv){zero + 1.0, zero, zero, zero};
    for (Py_ssize_t l = 0; l < n_lev; l++) {
        const int64_t v = lvar[l];
        Py_ssize_t q[LANES];
        for (int j = 0; j < LANES; j++) q[j] = pt[j] * n + v;
        const cddv xv = {gather(x[0], q), gather(x[1], q), gather(x[2], q), gather(x[3], q)};
        M[lidx[l]] = cdd_mul(M[lpar[l]], xv);
    }
    for (Py_ssize_t e = 0; e < n_eq; e++) {
        const Py_ssize_t a = eqs[e], z = (e + 1 < n_eq) ? eqs[e + 1] : n_terms;
        cddv acc = {zero, zero, zero, zero};
        for (Py_ssize_t t = a; t < z; t++) {
            Py_ssize_t q[LANES];
            for (int j = 0; j < LANES; j++) q[j] = rr[j] + t;
            const cddv ct = {gather(c[0], q), gather(c[1], q), gather(c[2], q), gather(c[3], q)};
            acc = cdd_add(acc, cdd_mul(M[tmono[t]], ct));
        }
        for (int j = 0; j < LANES && i0 + j < N; j++) {
            const Py_ssize_t q = (i0 + j) * n_eq + e;
            o[0][q] = acc.rh[j];
            o[1][q] = acc.rl[j];
            o[2][q] = acc.ih[j];
            o[3][q] = acc.il[j];
        }
    }
}

/* dd_residual(l_idx, l_parent, l_var, term_mono, eq_starts, n_mono, x (4: N x n), coef (4: R x K), rows (N,),
 *             out (4: N x n_eq))
 * The arguments and the results of _kernels.dd_residual: F_e(x_i) = sum over the terms of equation e of
 * coef[rows[i], t] * x_i^{e_t} in complex double-double (coef in sorted-term order). */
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
        int bad = 0;
        for (Py_ssize_t i = 0; i < N && !bad; i++) bad = rows[i] < 0 || rows[i] >= R;
        bad = bad || tree_out_of_range(lidx, lpar, lvar, n_lev, n_mono, n);
        for (Py_ssize_t e = 0; e < n_eq && !bad; e++) bad = eqs[e] < 0 || eqs[e] > n_terms;
        for (Py_ssize_t t = 0; t < n_terms && !bad; t++) bad = tmono[t] < 0 || tmono[t] >= n_mono;
        if (bad) {
            PyErr_SetString(PyExc_IndexError, "dd_residual: a row, monomial or term index is out of range");
            goto out;
        }
        cddv *M = workspace(n_mono, sizeof(cddv));
        if (!M) goto out;
        Py_BEGIN_ALLOW_THREADS;
        for (Py_ssize_t i0 = 0; i0 < N; i0 += LANES)
            residual_block(i0, N, n, K, n_lev, lidx, lpar, lvar, n_eq, eqs, n_terms, tmono, rows, x, c, o, M);
        Py_END_ALLOW_THREADS;
        free(M);
    }
ok:
    ret = Py_NewRef(Py_None);
out:
    return release(b, 18, ret);
}

/* The Jacobians of the points i0 .. i0 + LANES - 1 (the last point repeated past N), each n_J entries
 * (complex: re, im interleaved); M: workspace of n_mono. */
CLONES static void jacobian_block(Py_ssize_t i0, Py_ssize_t N, Py_ssize_t n, Py_ssize_t K, Py_ssize_t n_lev,
                                  const int64_t *lidx, const int64_t *lpar, const int64_t *lvar, Py_ssize_t n_d,
                                  const int64_t *dco, const double *dfa, const int64_t *dmo, Py_ssize_t G,
                                  const int64_t *dst, const int64_t *dtg, Py_ssize_t nJ, const int64_t *rows,
                                  const double *x, const double *coef, double *J, cv *M) {
    Py_ssize_t pt[LANES], rr[LANES];
    for (int j = 0; j < LANES; j++) {
        pt[j] = (i0 + j < N) ? i0 + j : N - 1;
        rr[j] = rows[pt[j]] * K;
    }
    const vd zero = {0.0};
    M[0] = (cv){zero + 1.0, zero};
    for (Py_ssize_t l = 0; l < n_lev; l++) {
        Py_ssize_t q[LANES];
        for (int j = 0; j < LANES; j++) q[j] = 2 * (pt[j] * n + lvar[l]);
        M[lidx[l]] = cv_mul(M[lpar[l]], (cv){gather(x, q), gather(x + 1, q)});
    }
    for (int j = 0; j < LANES && i0 + j < N; j++)
        for (Py_ssize_t e = 0; e < 2 * nJ; e++) J[(i0 + j) * 2 * nJ + e] = 0.0;
    for (Py_ssize_t g = 0; g < G; g++) {
        const Py_ssize_t a = dst[g], z = (g + 1 < G) ? dst[g + 1] : n_d;
        cv acc = {zero, zero};
        for (Py_ssize_t t = a; t < z; t++) {
            Py_ssize_t q[LANES];
            for (int j = 0; j < LANES; j++) q[j] = 2 * (rr[j] + dco[t]);
            const cv ct = {gather(coef, q) * dfa[t], gather(coef + 1, q) * dfa[t]};
            const cv term = cv_mul(ct, M[dmo[t]]);
            if (t == a)
                acc = term;
            else
                acc = (cv){acc.r + term.r, acc.i + term.i};
        }
        for (int j = 0; j < LANES && i0 + j < N; j++) {
            const Py_ssize_t q = (i0 + j) * 2 * nJ + 2 * dtg[g];
            J[q] = acc.r[j];
            J[q + 1] = acc.i[j];
        }
    }
}

/* jacobian(l_idx, l_parent, l_var, n_mono, n_terms, d_coef, d_factor, d_mono, d_starts, d_targets, x (N x n),
 *          coef (R x K), rows (N,), out (N x n_eq n))
 * The arguments and the results of _kernels.jacobian: dF/dx at points x (complex) with the coefficients
 * coef[rows[i]] (complex, original term order); entries without terms are 0. */
static PyObject *jacobian(PyObject *self, PyObject *args) {
    PyObject *ob[12];
    Py_ssize_t n_mono, K;
    if (!PyArg_ParseTuple(args, "OOOnnOOOOOOOOO", &ob[0], &ob[1], &ob[2], &n_mono, &K, &ob[3], &ob[4], &ob[5],
                          &ob[6], &ob[7], &ob[8], &ob[9], &ob[10], &ob[11]))
        return NULL;
    Buf b[12];
    memset(b, 0, sizeof(b));
    PyObject *ret = NULL;
    const Py_ssize_t sz[12] = {8, 8, 8, 8, 8, 8, 8, 8, 16, 16, 8, 16};
    for (int q = 0; q < 12; q++)
        if (get(ob[q], &b[q], sz[q], q == 11, "an array")) goto out;
    {
        const int64_t *lidx = b[0].b.buf, *lpar = b[1].b.buf, *lvar = b[2].b.buf, *dco = b[3].b.buf,
                      *dmo = b[5].b.buf, *dst = b[6].b.buf, *dtg = b[7].b.buf, *rows = b[10].b.buf;
        const double *dfa = b[4].b.buf, *x = b[8].b.buf, *coef = b[9].b.buf;
        double *J = b[11].b.buf;
        const Py_ssize_t n_lev = b[0].b.len / 8, n_d = b[3].b.len / 8, G = b[6].b.len / 8, N = b[10].b.len / 8;
        if (N == 0) goto ok;
        const Py_ssize_t n = b[8].b.len / 16 / N, nJ = b[11].b.len / 16 / N;
        const Py_ssize_t R = b[9].b.len / 16 / (K > 0 ? K : 1);
        int bad = (b[9].b.len / 16 != R * K) || b[4].b.len / 8 != n_d || b[5].b.len / 8 != n_d || b[7].b.len / 8 != G ||
                  b[8].b.len / 16 != N * n || b[11].b.len / 16 != N * nJ;
        for (Py_ssize_t i = 0; i < N && !bad; i++) bad = rows[i] < 0 || rows[i] >= R;
        for (Py_ssize_t g = 0; g < G && !bad; g++) bad = dtg[g] < 0 || dtg[g] >= nJ || dst[g] < 0 || dst[g] > n_d;
        for (Py_ssize_t t = 0; t < n_d && !bad; t++) bad = dco[t] < 0 || dco[t] >= K || dmo[t] < 0 || dmo[t] >= n_mono;
        bad = bad || tree_out_of_range(lidx, lpar, lvar, n_lev, n_mono, n);
        if (bad) {
            PyErr_SetString(PyExc_ValueError, "jacobian: array sizes or indices do not match");
            goto out;
        }
        cv *M = workspace(n_mono, sizeof(cv));
        if (!M) goto out;
        Py_BEGIN_ALLOW_THREADS;
        for (Py_ssize_t i0 = 0; i0 < N; i0 += LANES)
            jacobian_block(i0, N, n, K, n_lev, lidx, lpar, lvar, n_d, dco, dfa, dmo, G, dst, dtg, nJ, rows, x, coef, J, M);
        Py_END_ALLOW_THREADS;
        free(M);
    }
ok:
    ret = Py_NewRef(Py_None);
out:
    return release(b, 12, ret);
}

static PyMethodDef methods[] = {
    {"jacobian", jacobian, METH_VARARGS, "dF/dx of a system at points with per-row coefficients, LANES points at a time."},
    {"dd_residual", dd_residual, METH_VARARGS, "Residuals of a system in complex double-double, LANES points at a time."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ddkernels",
                                    "Double-double residuals of polynomial systems, several points at a time.", -1, methods};

PyMODINIT_FUNC PyInit__ddkernels(void) { return PyModule_Create(&module); }
