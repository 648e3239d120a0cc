/* Small dense linear algebra: LU with partial pivoting (LAPACK getrf/getrs semantics).
 *
 * Matrices are row-major n x n arrays of at most NIBBLE_MAX_DIM rows. The pivot of column j is
 * the first row of largest |a(i, j)|, rows are swapped whole, and the multipliers are formed with
 * the reciprocal of the pivot, as LAPACK's dgetf2 does: the Python units factor the same
 * matrices with LAPACK, so both pick the same pivots and agree to rounding.
 */
#ifndef NIBBLE_LINALG_H
#define NIBBLE_LINALG_H

#include <stddef.h>

#include "nibble_unit.h"

typedef struct {
    size_t n;
    double a[NIBBLE_MAX_DIM * NIBBLE_MAX_DIM]; /* L (unit, below the diagonal) and U */
    int pivot[NIBBLE_MAX_DIM];                 /* row swapped with row j at step j */
    /* The nonzero off-diagonal entries of each row of L and of U, in column order (the units'
     * Newton matrices are sparse; the substitutions skip the zeros, which changes no result). */
    int lower_start[NIBBLE_MAX_DIM + 1], upper_start[NIBBLE_MAX_DIM + 1];
    int lower_col[NIBBLE_MAX_DIM * NIBBLE_MAX_DIM / 2], upper_col[NIBBLE_MAX_DIM * NIBBLE_MAX_DIM / 2];
    double lower_val[NIBBLE_MAX_DIM * NIBBLE_MAX_DIM / 2], upper_val[NIBBLE_MAX_DIM * NIBBLE_MAX_DIM / 2];
    double diagonal[NIBBLE_MAX_DIM];
} NibbleLu;

/* Factor the n x n matrix a into lu. Returns 0, or j + 1 if U(j, j) is exactly zero (singular). */
int nibble_lu_factor(NibbleLu *lu, size_t n, const double *a);

/* Solve A x = b in place (b becomes x) with a factorisation from nibble_lu_factor. */
void nibble_lu_solve(const NibbleLu *lu, double *b);

/* np.linalg.solve: factor a copy of a and solve for b in place. Returns 0 or nonzero if singular. */
int nibble_solve(size_t n, const double *a, double *b);

/* A complex number as two doubles: C99's complex types are not C++ and not MSVC's C, and their
 * arithmetic calls libgcc (__muldc3, __divdc3), which a Windows DLL would then import. */
typedef struct {
    double re, im;
} NibbleComplex;

/* The same for complex matrices (pivot on |re| + |im| as LAPACK's izamax), solving for the n_rhs
 * columns of the row-major n x n_rhs matrix b in place. Returns 0 or nonzero if singular. Used
 * once per parameter set (the tire's fixed-hub transfer). */
int nibble_complex_solve_many(size_t n, NibbleComplex *a, NibbleComplex *b, size_t n_rhs);

#endif /* NIBBLE_LINALG_H */
