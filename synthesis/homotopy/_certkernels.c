/* Compiled interval arithmetic of the batched Krawczyk test (synthesis.homotopy.certify).
 *
 * The same operations as the numpy formulas of certify.py, row by row (a row's result
 * does not depend on the other rows), in the same order, so the same bits:
 *
 *   mul         the product of two intervals: the four endpoint products, their min and
 *               max (NaN-propagating, as np.minimum / np.maximum), moved one ulp
 *               outward by nextafter (certify._mul)
 *   sums        a group of k terms summed as np.add.reduceat sums it (the first term plus
 *               numpy's pairwise sum of the others), a whole row as ndarray.sum sums it
 *               (zero plus the pairwise sum), each widened by the a priori bound
 *               gamma_{2k+2} sum|terms| (1 + 4u) (certify._sum_reduceat, certify._sum_last)
 *
 * and on them the enclosures of the Krawczyk operator: the coefficients of a
 * PolynomialMap at the parameters (certify._polynomial_map_intervals), Y F(x~) at the
 * points, the Jacobian over the boxes in midpoint-radius form (the operands of the matrix
 * products that certify._float_times_interval_matrix leaves to BLAS), and K(X) from those
 * products. Every operation is plain IEEE double arithmetic (built with
 * -ffp-contract=off: no fused multiply-adds).
 *
 * The interface is the buffer protocol only (no numpy headers): C-contiguous arrays of
 * int64, float64 and uint8, checked by item size.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const double U = 0x1p-53; /* the unit roundoff, certify._U */

/* nextafter(x, -inf) and nextafter(x, +inf) (as np.nextafter: the C library's), by the bits:
 * the neighbour of a finite nonzero x is one unit away in its integer representation, up
 * in magnitude for x > 0 going up, down for x < 0 (no branch on the sign); zeros,
 * infinities and NaN take the library's function */
static inline int64_t bits(double x) {
    int64_t i;
    memcpy(&i, &x, sizeof i);
    return i;
}
static inline double from_bits(int64_t i) {
    double x;
    memcpy(&x, &i, sizeof x);
    return x;
}
static inline int ordinary(int64_t i) { return (uint64_t)((i & INT64_MAX) - 1) < (uint64_t)0x7fefffffffffffffLL; }
static inline double down(double x) {
    int64_t i = bits(x);
    return ordinary(i) ? from_bits(i - ((i >> 63) | 1)) : nextafter(x, -INFINITY);
}
static inline double up(double x) {
    int64_t i = bits(x);
    return ordinary(i) ? from_bits(i + ((i >> 63) | 1)) : nextafter(x, INFINITY);
}

/* np.minimum / np.maximum: NaN if either is NaN */
static inline double vmin(double a, double b) { return (a < b || a != a) ? a : b; }
static inline double vmax(double a, double b) { return (a > b || a != a) ? a : b; }

/* certify._mul */
static inline void imul(double alo, double ahi, double blo, double bhi, double *lo, double *hi) {
    double p1 = alo * blo, p2 = alo * bhi, p3 = ahi * blo, p4 = ahi * bhi;
    *lo = down(vmin(vmin(p1, p2), vmin(p3, p4)));
    *hi = up(vmax(vmax(p1, p2), vmax(p3, p4)));
}

/* numpy's pairwise summation (numpy/_core/src/umath/loops_utils.h.src, PW_BLOCKSIZE 128) */
static double pairwise(const double *a, Py_ssize_t n, Py_ssize_t s) {
    if (n < 8) {
        double res = -0.0;
        for (Py_ssize_t i = 0; i < n; i++) res += a[i * s];
        return res;
    } else if (n <= 128) {
        double r[8], res;
        Py_ssize_t i;
        for (int j = 0; j < 8; j++) r[j] = a[j * s];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++) r[j] += a[(i + j) * s];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i * s];
        return res;
    }
    Py_ssize_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise(a, n2, s) + pairwise(a + n2 * s, n - n2, s);
}

/* a group of n >= 1 terms as np.add.reduceat sums it; a row as ndarray.sum sums it */
static inline double sum_group(const double *a, Py_ssize_t n) { return n > 1 ? a[0] + pairwise(a + 1, n - 1, 1) : a[0]; }
static inline double sum_row(const double *a, Py_ssize_t n) { return 0.0 + pairwise(a, n, 1); }

static inline double gamma_k(double k) { return k * U / (1.0 - k * U); }

/* certify._sum_reduceat for one group: lo/hi the terms, m scratch for their magnitudes */
static inline void isum_group(const double *lo, const double *hi, double *m, Py_ssize_t n, double *slo,
                              double *shi) {
    for (Py_ssize_t t = 0; t < n; t++) m[t] = vmax(fabs(lo[t]), fabs(hi[t]));
    double err = up(gamma_k((double)(2 * n + 2)) * sum_group(m, n) * (1.0 + 4 * U));
    *slo = down(sum_group(lo, n) - err);
    *shi = up(sum_group(hi, n) + err);
}

/* certify._sum_last for one row */
static inline void isum_row(const double *lo, const double *hi, double *m, Py_ssize_t n, double *slo, double *shi) {
    for (Py_ssize_t t = 0; t < n; t++) m[t] = vmax(fabs(lo[t]), fabs(hi[t]));
    double err = up(gamma_k((double)(2 * n + 2)) * sum_row(m, n) * (1.0 + 4 * U));
    *slo = down(sum_row(lo, n) - err);
    *shi = up(sum_row(hi, n) + err);
}

typedef struct {
    Py_buffer b;
    int held;
} Buf;

static int get(PyObject *o, Buf *b, Py_ssize_t itemsize, int writable) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, &b->b, flags) < 0) return -1;
    b->held = 1;
    if (b->b.itemsize != itemsize) {
        PyErr_Format(PyExc_TypeError, "certification kernel: an array has item size %zd, expected %zd", b->b.itemsize,
                     itemsize);
        return -1;
    }
    return 0;
}

/* take the buffers of args (types: 'i' int64, 'd' float64, 'D' float64 written, 'B' uint8 written) */
static int get_all(PyObject *args, const char *types, Buf *b) {
    Py_ssize_t n = (Py_ssize_t)strlen(types);
    if (!PyTuple_Check(args) || PyTuple_GET_SIZE(args) != n) {
        PyErr_Format(PyExc_TypeError, "certification kernel: expected %zd arguments", n);
        return -1;
    }
    for (Py_ssize_t q = 0; q < n; q++) {
        char t = types[q];
        if (get(PyTuple_GET_ITEM(args, q), &b[q], t == 'B' ? 1 : 8, t == 'D' || t == 'B')) return -1;
    }
    return 0;
}

static void release_all(Buf *b, int n) {
    for (int q = 0; q < n; q++)
        if (b[q].held) PyBuffer_Release(&b[q].b);
}

#define LEN(q) (b[q].b.len / b[q].b.itemsize)
#define I64(q) ((const int64_t *)b[q].b.buf)
#define F64(q) ((double *)b[q].b.buf)

static int bad_sizes(const char *what) {
    PyErr_Format(PyExc_ValueError, "certification kernel (%s): array sizes or indices do not match", what);
    return -1;
}

/* scratch space of n doubles, freed by run(); -1 (MemoryError set) when there is none */
static int scratch(double **work, Py_ssize_t n) {
    *work = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    if (*work) return 0;
    PyErr_NoMemory();
    return -1;
}

/* a kernel's body: its buffers (as get_all took them) and the scratch it may allocate;
 * 0, or -1 with the Python error set */
typedef int (*Body)(Buf *b, double **work);

static PyObject *run(PyObject *args, const char *types, Body body) {
    Buf b[24];
    double *work = NULL;
    PyObject *ret = NULL;
    memset(b, 0, sizeof(b));
    if (strlen(types) <= 24 && get_all(args, types, b) == 0 && body(b, &work) == 0) {
        Py_INCREF(Py_None);
        ret = Py_None;
    }
    free(work);
    release_all(b, 24);
    return ret;
}

/* the interval monomials of a point or box (lo, hi: n values) along a monomial tree */
static void monomials(const int64_t *idx, const int64_t *par, const int64_t *var, Py_ssize_t n_lev, const double *lo,
                      const double *hi, double *Mlo, double *Mhi) {
    Mlo[0] = Mhi[0] = 1.0;
    for (Py_ssize_t l = 0; l < n_lev; l++)
        imul(Mlo[par[l]], Mhi[par[l]], lo[var[l]], hi[var[l]], &Mlo[idx[l]], &Mhi[idx[l]]);
}

static int check_tree(const int64_t *idx, const int64_t *par, const int64_t *var, Py_ssize_t n_lev, Py_ssize_t n_mono,
                      Py_ssize_t n_var) {
    for (Py_ssize_t l = 0; l < n_lev; l++)
        if (idx[l] < 1 || idx[l] >= n_mono || par[l] < 0 || par[l] >= n_mono || var[l] < 0 || var[l] >= n_var) return 0;
    return 1;
}

static int check_index(const int64_t *a, Py_ssize_t n, Py_ssize_t bound) {
    for (Py_ssize_t k = 0; k < n; k++)
        if (a[k] < 0 || a[k] >= bound) return 0;
    return 1;
}

/* groups of terms start at starts[0] = 0 < starts[1] < ... < n_terms */
static int check_starts(const int64_t *st, Py_ssize_t G, Py_ssize_t n_terms) {
    if (G == 0) return n_terms == 0;
    if (st[0] != 0) return 0;
    for (Py_ssize_t g = 0; g < G; g++)
        if (st[g] >= (g + 1 < G ? st[g + 1] : n_terms)) return 0;
    return 1;
}

/* poly_intervals(l_idx, l_parent, l_var, n_mono (1,), t_mono, t_coef, starts, present, p (M x n_p),
 *                lo (M x n_out), hi (M x n_out))
 * certify._polynomial_map_intervals: the outputs of a PolynomialMap with integer coefficients t_coef
 * (terms sorted by output, groups at starts, written to outputs present) at real points p; outputs
 * without terms are zero. */
static int poly_intervals_body(Buf *b, double **work) {
    const int64_t *idx = I64(0), *par = I64(1), *var = I64(2), *tm = I64(4), *st = I64(6), *pr = I64(7);
    const double *a = F64(5), *p = F64(8);
    double *lo = F64(9), *hi = F64(10);
    const Py_ssize_t n_lev = LEN(0), n_mono = LEN(3) == 1 ? I64(3)[0] : -1, T = LEN(4), G = LEN(6);
    /* p (rows x n_p) and lo, hi (rows x n_out) give their shapes */
    if (n_mono < 1 || LEN(5) != T || LEN(7) != G || LEN(1) != n_lev || LEN(2) != n_lev || b[8].b.ndim != 2 ||
        b[9].b.ndim != 2 || LEN(10) != LEN(9))
        return bad_sizes("poly_intervals");
    const Py_ssize_t rows = b[9].b.shape[0], n_out = b[9].b.shape[1], n_p = b[8].b.shape[1];
    if (rows == 0) return 0;
    if (b[8].b.shape[0] != rows || !check_tree(idx, par, var, n_lev, n_mono, n_p) || !check_index(tm, T, n_mono) ||
        !check_index(pr, G, n_out) || !check_starts(st, G, T))
        return bad_sizes("poly_intervals");
    if (scratch(work, 2 * n_mono + 3 * T + 1)) return -1;
    double *Mlo = *work, *Mhi = *work + n_mono, *tlo = Mhi + n_mono, *thi = tlo + T, *mag = thi + T;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t i = 0; i < rows; i++) {
        const double *pi = p + i * n_p;
        double *loi = lo + i * n_out, *hii = hi + i * n_out;
        monomials(idx, par, var, n_lev, pi, pi, Mlo, Mhi);
        for (Py_ssize_t t = 0; t < T; t++) imul(a[t], a[t], Mlo[tm[t]], Mhi[tm[t]], &tlo[t], &thi[t]);
        for (Py_ssize_t k = 0; k < n_out; k++) loi[k] = hii[k] = 0.0;
        for (Py_ssize_t g = 0; g < G; g++) {
            Py_ssize_t s = st[g], z = g + 1 < G ? st[g + 1] : T;
            isum_group(tlo + s, thi + s, mag, z - s, &loi[pr[g]], &hii[pr[g]]);
        }
    }
    Py_END_ALLOW_THREADS;
    return 0;
}

static PyObject *poly_intervals(PyObject *self, PyObject *args) { return run(args, "iiiiidiidDD", poly_intervals_body); }

/* residual_times(l_idx, l_parent, l_var, n_mono (1,), term_mono, eq_starts, x (M x n), clo, chi (R x K), rows (M,),
 *                Y (M x n_eq x n_eq), yflo, yfhi (M x n_eq))
 * Y F(x~) for the points x~: F enclosed at the point (certify.IntervalEvaluator.F with lo = hi = x~; the
 * coefficients clo/chi in sorted-term order, row rows[i] for point i), then the products Y F and their
 * sums (certify._scale, certify._sum_last). */
static int residual_times_body(Buf *b, double **work) {
    const int64_t *idx = I64(0), *par = I64(1), *var = I64(2), *tm = I64(4), *eqs = I64(5), *rows = I64(9);
    const double *x = F64(6), *clo = F64(7), *chi = F64(8), *Y = F64(10);
    double *yflo = F64(11), *yfhi = F64(12);
    const Py_ssize_t n_lev = LEN(0), n_mono = LEN(3) == 1 ? I64(3)[0] : -1, K = LEN(4), G = LEN(5), M = LEN(9);
    if (M == 0) return 0;
    const Py_ssize_t n = LEN(6) / M, R = K ? LEN(7) / K : 0;
    if (n_mono < 1 || LEN(6) != M * n || LEN(7) != R * K || LEN(8) != R * K || LEN(10) != M * G * G ||
        LEN(11) != M * G || LEN(12) != M * G || LEN(1) != n_lev || LEN(2) != n_lev ||
        !check_tree(idx, par, var, n_lev, n_mono, n) || !check_index(tm, K, n_mono) || !check_starts(eqs, G, K) ||
        !check_index(rows, M, R))
        return bad_sizes("residual_times");
    if (scratch(work, 2 * n_mono + 3 * K + 5 * G + 1)) return -1;
    double *Mlo = *work, *Mhi = Mlo + n_mono, *tlo = Mhi + n_mono, *thi = tlo + K, *mag = thi + K;
    double *flo = mag + K, *fhi = flo + G, *plo = fhi + G, *phi = plo + G, *pm = phi + G;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t i = 0; i < M; i++) {
        const double *xi = x + i * n, *cl = clo + rows[i] * K, *ch = chi + rows[i] * K, *Yi = Y + i * G * G;
        monomials(idx, par, var, n_lev, xi, xi, Mlo, Mhi);
        for (Py_ssize_t t = 0; t < K; t++) imul(cl[t], ch[t], Mlo[tm[t]], Mhi[tm[t]], &tlo[t], &thi[t]);
        for (Py_ssize_t e = 0; e < G; e++) {
            Py_ssize_t s = eqs[e], z = e + 1 < G ? eqs[e + 1] : K;
            isum_group(tlo + s, thi + s, mag, z - s, &flo[e], &fhi[e]);
        }
        for (Py_ssize_t r = 0; r < G; r++) {
            for (Py_ssize_t j = 0; j < G; j++) { /* certify._scale */
                double u = Yi[r * G + j] * flo[j], v = Yi[r * G + j] * fhi[j];
                plo[j] = down(vmin(u, v));
                phi[j] = up(vmax(u, v));
            }
            isum_row(plo, phi, pm, G, &yflo[i * G + r], &yfhi[i * G + r]);
        }
    }
    Py_END_ALLOW_THREADS;
    return 0;
}

static PyObject *residual_times(PyObject *self, PyObject *args) { return run(args, "iiiiiidddidDD", residual_times_body); }

/* jacobian_box(l_idx, l_parent, l_var, n_mono (1,), d_term, d_factor, d_mono, d_starts, d_targets, x (M x n),
 *              rho (1,), clo, chi (R x K), rows (M,), Xlo, Xhi (M x n), c, abs_c, r (M x n_eq x n))
 * The box X = [x~ - r, x~ + r], r = rho (1 + |x~|) rounded up, and the Jacobian enclosed over it
 * (certify.IntervalEvaluator.J) in the midpoint-radius form of certify._float_times_interval_matrix:
 * c = (lo + hi) / 2, |c|, and the radius r rounded up. */
static int jacobian_box_body(Buf *b, double **work) {
    const int64_t *idx = I64(0), *par = I64(1), *var = I64(2), *dt = I64(4), *dm = I64(6), *dst = I64(7),
                  *dtg = I64(8), *rows = I64(13);
    const double *df = F64(5), *x = F64(9), *clo = F64(11), *chi = F64(12);
    double *Xlo = F64(14), *Xhi = F64(15), *cm = F64(16), *ca = F64(17), *cr = F64(18);
    const Py_ssize_t n_lev = LEN(0), n_mono = LEN(3) == 1 ? I64(3)[0] : -1, D = LEN(4), G = LEN(7), M = LEN(13);
    if (M == 0) return 0;
    const Py_ssize_t n = LEN(9) / M, nJ = LEN(16) / M;
    const double rho = LEN(10) == 1 ? F64(10)[0] : NAN;
    /* clo is (R x Kc): its shape gives the number of coefficients */
    const Py_ssize_t R = b[11].b.ndim == 2 ? b[11].b.shape[0] : 0, Kc = b[11].b.ndim == 2 ? b[11].b.shape[1] : 0;
    if (n_mono < 1 || LEN(9) != M * n || LEN(10) != 1 || b[11].b.ndim != 2 || LEN(12) != R * Kc ||
        LEN(14) != M * n || LEN(15) != M * n || LEN(16) != M * nJ || LEN(17) != M * nJ || LEN(18) != M * nJ ||
        LEN(5) != D || LEN(6) != D || LEN(8) != G || LEN(1) != n_lev || LEN(2) != n_lev ||
        !check_tree(idx, par, var, n_lev, n_mono, n) || !check_index(dt, D, Kc) || !check_index(dm, D, n_mono) ||
        !check_starts(dst, G, D) || !check_index(dtg, G, nJ) || !check_index(rows, M, R))
        return bad_sizes("jacobian_box");
    if (scratch(work, 2 * n_mono + 5 * D + 2 * nJ + 1)) return -1;
    double *Mlo = *work, *Mhi = Mlo + n_mono, *dlo = Mhi + n_mono, *dhi = dlo + D, *tlo = dhi + D, *thi = tlo + D;
    double *mag = thi + D, *Jlo = mag + D, *Jhi = Jlo + nJ;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t i = 0; i < M; i++) {
        const double *xi = x + i * n, *cl = clo + rows[i] * Kc, *ch = chi + rows[i] * Kc;
        double *lo = Xlo + i * n, *hi = Xhi + i * n;
        for (Py_ssize_t k = 0; k < n; k++) {
            double r = up(rho * (1.0 + fabs(xi[k])));
            lo[k] = down(xi[k] - r);
            hi[k] = up(xi[k] + r);
        }
        monomials(idx, par, var, n_lev, lo, hi, Mlo, Mhi);
        /* coefficient x exponent, then x monomial */
        for (Py_ssize_t t = 0; t < D; t++) imul(cl[dt[t]], ch[dt[t]], df[t], df[t], &dlo[t], &dhi[t]);
        for (Py_ssize_t t = 0; t < D; t++) imul(dlo[t], dhi[t], Mlo[dm[t]], Mhi[dm[t]], &tlo[t], &thi[t]);
        for (Py_ssize_t q = 0; q < nJ; q++) Jlo[q] = Jhi[q] = 0.0;
        for (Py_ssize_t g = 0; g < G; g++) {
            Py_ssize_t s = dst[g], z = g + 1 < G ? dst[g + 1] : D;
            isum_group(tlo + s, thi + s, mag, z - s, &Jlo[dtg[g]], &Jhi[dtg[g]]);
        }
        for (Py_ssize_t q = 0; q < nJ; q++) {
            double c = 0.5 * (Jlo[q] + Jhi[q]);
            cm[i * nJ + q] = c;
            ca[i * nJ + q] = fabs(c);
            cr[i * nJ + q] = up(vmax(up(Jhi[q] - c), up(c - Jlo[q])));
        }
    }
    Py_END_ALLOW_THREADS;
    return 0;
}

static PyObject *jacobian_box(PyObject *self, PyObject *args) { return run(args, "iiiiidiiiddddiDDDDD", jacobian_box_body); }

/* krawczyk_test(x (M x n), Xlo, Xhi (M x n), yflo, yfhi (M x n), C, P1, P2 (M x n x n), g (1,), inside (M,) uint8,
 *               contraction (M,))
 * From the products C = Y c, P1 = |Y| |c|, P2 = |Y| r (BLAS, certify._float_times_interval_matrix) to
 * K(X) = x~ - Y F(x~) + (I - Y F'(X)) (X - x~) and the test of certify.krawczyk_batch: inside[i] when K(X)
 * lies in the interior of X, contraction[i] the largest width(K) / width(X). */
static int krawczyk_test_body(Buf *b, double **work) {
    const double *x = F64(0), *Xlo = F64(1), *Xhi = F64(2), *yflo = F64(3), *yfhi = F64(4), *C = F64(5),
                 *P1 = F64(6), *P2 = F64(7);
    unsigned char *inside = (unsigned char *)b[9].b.buf;
    double *contraction = F64(10);
    const Py_ssize_t M = LEN(9);
    if (M == 0) return 0;
    const Py_ssize_t n = LEN(0) / M;
    if (LEN(0) != M * n || LEN(1) != M * n || LEN(2) != M * n || LEN(3) != M * n || LEN(4) != M * n ||
        LEN(5) != M * n * n || LEN(6) != M * n * n || LEN(7) != M * n * n || LEN(8) != 1 || LEN(10) != M)
        return bad_sizes("krawczyk_test");
    const double g = F64(8)[0], widen = 1.0 + 2.0 * g + 8.0 * U;
    if (scratch(work, 5 * n + 1)) return -1;
    double *dlo = *work, *dhi = dlo + n, *qlo = dhi + n, *qhi = qlo + n, *mag = qhi + n;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t i = 0; i < M; i++) {
        const double *xi = x + i * n, *lo = Xlo + i * n, *hi = Xhi + i * n;
        int in = 1;
        double worst = -INFINITY;
        int nan = 0;
        for (Py_ssize_t j = 0; j < n; j++) {
            dlo[j] = down(lo[j] - xi[j]);
            dhi[j] = up(hi[j] - xi[j]);
        }
        for (Py_ssize_t a = 0; a < n; a++) {
            for (Py_ssize_t j = 0; j < n; j++) {
                Py_ssize_t q = (i * n + a) * n + j;
                double rad = up(up(g * P1[q] + P2[q]) * widen);
                double yjlo = down(C[q] - rad), yjhi = up(C[q] + rad);
                double e = a == j ? 1.0 : 0.0;
                imul(down(e - yjhi), up(e - yjlo), dlo[j], dhi[j], &qlo[j], &qhi[j]);
            }
            double slo, shi;
            isum_row(qlo, qhi, mag, n, &slo, &shi);
            double klo = down(down(xi[a] - yfhi[i * n + a]) + slo);
            double khi = up(up(xi[a] - yflo[i * n + a]) + shi);
            in &= (klo > lo[a]) & (khi < hi[a]);
            double w = (khi - klo) / (hi[a] - lo[a]);
            if (w != w) nan = 1;
            else if (w > worst) worst = w;
        }
        inside[i] = (unsigned char)in;
        contraction[i] = nan ? NAN : worst;
    }
    Py_END_ALLOW_THREADS;
    return 0;
}

static PyObject *krawczyk_test(PyObject *self, PyObject *args) { return run(args, "dddddddddBD", krawczyk_test_body); }

static PyMethodDef methods[] = {
    {"poly_intervals", poly_intervals, METH_VARARGS, "Interval outputs of a PolynomialMap at real points (see the source)."},
    {"residual_times", residual_times, METH_VARARGS, "Y F(x) enclosed at points (see the source)."},
    {"jacobian_box", jacobian_box, METH_VARARGS, "Boxes and the Jacobian enclosed over them, midpoint-radius (see the source)."},
    {"krawczyk_test", krawczyk_test, METH_VARARGS, "The Krawczyk operator's enclosure and test (see the source)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_certkernels",
                                    "Compiled interval arithmetic of the batched Krawczyk test.", -1, methods};

PyMODINIT_FUNC PyInit__certkernels(void) { return PyModule_Create(&module); }
