/* Dense LU with partial pivoting; see nibble_linalg.h. */
#include "nibble_linalg.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* The magnitude LAPACK pivots on: |x| for a real matrix (idamax), |re| + |im| for a complex one (izamax). */
typedef double (*Magnitude)(const void *a, size_t index);

static double real_magnitude(const void *a, size_t index)
{
    return fabs(((const double *)a)[index]);
}

static double complex_magnitude(const void *a, size_t index)
{
    const NibbleComplex z = ((const NibbleComplex *)a)[index];
    return fabs(z.re) + fabs(z.im);
}

/* a b as C99's complex multiplication computes it for finite parts (GCC's inline code) */
static NibbleComplex product(NibbleComplex a, NibbleComplex b)
{
    const NibbleComplex p = {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re};
    return p;
}

static NibbleComplex difference(NibbleComplex a, NibbleComplex b)
{
    const NibbleComplex d = {a.re - b.re, a.im - b.im};
    return d;
}

/* a / b by Smith's algorithm (as libgcc's __divdc3 for operands of ordinary size): the ratio of
 * the smaller to the larger part of b keeps the intermediate products in range. */
static NibbleComplex quotient(NibbleComplex a, NibbleComplex b)
{
    NibbleComplex q;
    if (fabs(b.re) >= fabs(b.im)) {
        const double ratio = b.im / b.re, denominator = b.re + b.im * ratio;
        q.re = (a.re + a.im * ratio) / denominator;
        q.im = (a.im - a.re * ratio) / denominator;
    } else {
        const double ratio = b.re / b.im, denominator = b.im + b.re * ratio;
        q.re = (a.re * ratio + a.im) / denominator;
        q.im = (a.im * ratio - a.re) / denominator;
    }
    return q;
}

/* The pivot of column j of the row-major n x n matrix a: the first row i >= j of the largest
 * magnitude, which goes to *largest. */
static size_t pivot_row(const void *a, size_t n, size_t j, Magnitude magnitude, double *largest)
{
    size_t p = j;
    double biggest = magnitude(a, j * n + j);
    for (size_t i = j + 1; i < n; ++i) {
        const double v = magnitude(a, i * n + j);
        if (v > biggest) {
            biggest = v;
            p = i;
        }
    }
    *largest = biggest;
    return p;
}

/* Index the nonzeros of L and U row by row (U's in descending column order, the order of the
 * back substitution). */
static void pack_triangles(NibbleLu *lu)
{
    const size_t n = lu->n;
    int nl = 0, nu = 0;
    for (size_t i = 0; i < n; ++i) {
        const double *row = lu->a + i * n;
        lu->lower_start[i] = nl;
        for (size_t k = 0; k < i; ++k)
            if (row[k] != 0.0) {
                lu->lower_col[nl] = (int)k;
                lu->lower_val[nl++] = row[k];
            }
        lu->upper_start[i] = nu;
        for (size_t k = n - 1; k > i; --k)
            if (row[k] != 0.0) {
                lu->upper_col[nu] = (int)k;
                lu->upper_val[nu++] = row[k];
            }
        lu->diagonal[i] = row[i];
    }
    lu->lower_start[n] = nl;
    lu->upper_start[n] = nu;
}

int nibble_lu_factor(NibbleLu *lu, size_t n, const double *a)
{
    double *m = lu->a;
    int info = 0;
    lu->n = n;
    memcpy(m, a, n * n * sizeof(double));
    for (size_t j = 0; j < n; ++j) {
        double biggest;
        const size_t p = pivot_row(m, n, j, real_magnitude, &biggest); /* idamax */
        lu->pivot[j] = (int)p;
        if (m[p * n + j] == 0.0) {
            if (info == 0)
                info = (int)j + 1;
            continue; /* LAPACK goes on; the factorisation is unusable either way */
        }
        if (p != j) {
            for (size_t k = 0; k < n; ++k) {
                double swap = m[j * n + k];
                m[j * n + k] = m[p * n + k];
                m[p * n + k] = swap;
            }
        }
        double pivot = m[j * n + j];
        if (fabs(pivot) >= DBL_MIN) {
            double reciprocal = 1.0 / pivot;
            for (size_t i = j + 1; i < n; ++i)
                m[i * n + j] *= reciprocal;
        } else {
            for (size_t i = j + 1; i < n; ++i)
                m[i * n + j] /= pivot;
        }
        /* rank-one update of the trailing block */
        const double *pivot_row = m + j * n;
        for (size_t i = j + 1; i < n; ++i) {
            double *row = m + i * n;
            const double l = row[j];
            if (l == 0.0)
                continue; /* the units' Jacobians are sparse; subtracting 0 * u changes nothing */
            for (size_t k = j + 1; k < n; ++k)
                row[k] -= l * pivot_row[k];
        }
    }
    pack_triangles(lu);
    return info;
}

void nibble_lu_solve(const NibbleLu *lu, double *b)
{
    const size_t n = lu->n;
    for (size_t j = 0; j < n; ++j) { /* row interchanges, in order (dlaswp) */
        size_t p = (size_t)lu->pivot[j];
        if (p != j) {
            double swap = b[j];
            b[j] = b[p];
            b[p] = swap;
        }
    }
    /* L y = b (L unit lower) and U x = y, row by row: each b[i] receives its updates in the same
     * order as in the column-oriented substitution of the reference dtrsv, so the result is the
     * same; the zeros of L and U, whose updates change nothing, are skipped. */
    for (size_t i = 1; i < n; ++i) {
        double s = b[i];
        for (int e = lu->lower_start[i]; e < lu->lower_start[i + 1]; ++e)
            s -= b[lu->lower_col[e]] * lu->lower_val[e];
        b[i] = s;
    }
    for (size_t i = n; i-- > 0;) {
        double s = b[i];
        for (int e = lu->upper_start[i]; e < lu->upper_start[i + 1]; ++e)
            s -= b[lu->upper_col[e]] * lu->upper_val[e];
        b[i] = s / lu->diagonal[i];
    }
}

int nibble_solve(size_t n, const double *a, double *b)
{
    NibbleLu lu;
    if (nibble_lu_factor(&lu, n, a) != 0)
        return 1;
    nibble_lu_solve(&lu, b);
    return 0;
}

int nibble_complex_solve_many(size_t n, NibbleComplex *a, NibbleComplex *b, size_t n_rhs)
{
    static const NibbleComplex one = {1.0, 0.0};
    for (size_t j = 0; j < n; ++j) {
        double biggest;
        const size_t p = pivot_row(a, n, j, complex_magnitude, &biggest); /* izamax */
        if (biggest == 0.0)
            return (int)j + 1;
        if (p != j) {
            for (size_t k = 0; k < n; ++k) {
                NibbleComplex swap = a[j * n + k];
                a[j * n + k] = a[p * n + k];
                a[p * n + k] = swap;
            }
            for (size_t k = 0; k < n_rhs; ++k) {
                NibbleComplex swap = b[j * n_rhs + k];
                b[j * n_rhs + k] = b[p * n_rhs + k];
                b[p * n_rhs + k] = swap;
            }
        }
        const NibbleComplex reciprocal = quotient(one, a[j * n + j]);
        for (size_t i = j + 1; i < n; ++i) {
            const NibbleComplex l = product(a[i * n + j], reciprocal);
            a[i * n + j] = l;
            for (size_t k = j + 1; k < n; ++k)
                a[i * n + k] = difference(a[i * n + k], product(l, a[j * n + k]));
            for (size_t k = 0; k < n_rhs; ++k)
                b[i * n_rhs + k] = difference(b[i * n_rhs + k], product(l, b[j * n_rhs + k]));
        }
    }
    for (size_t k = n; k-- > 0;) {
        for (size_t r = 0; r < n_rhs; ++r) {
            NibbleComplex v = b[k * n_rhs + r];
            for (size_t i = k + 1; i < n; ++i)
                v = difference(v, product(a[k * n + i], b[i * n_rhs + r]));
            b[k * n_rhs + r] = quotient(v, a[k * n + k]);
        }
    }
    return 0;
}
