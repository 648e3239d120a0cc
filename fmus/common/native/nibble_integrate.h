/* Fixed-substep implicit integrators of the units, written once for all of them.
 *
 * - TR-BDF2 (fmus/common/integrate.py): trapezoid to t + gamma h, BDF2 to t + h, gamma = 2 - sqrt 2,
 *   one Newton matrix I - d h J for both stages, simplified Newton iterations.
 * - ROS2, the two-stage Rosenbrock-W method of the suspension (fmus/suspension/equations.py):
 *   W supplied by the unit (the design-point Jacobian), a projection after every substep.
 *
 * Both do the floating-point operations of the Python in the same order (same stages, same
 * Newton tolerances and iteration limits, same substep grid), so a unit reproduces its
 * pythonfmu build to rounding.
 */
#ifndef NIBBLE_INTEGRATE_H
#define NIBBLE_INTEGRATE_H

#include <stddef.h>

#include "nibble_linalg.h"
#include "nibble_unit.h"

/* dy/dt = f(t, y) and its Jacobian (row-major n x n); ctx is the unit's step context. */
typedef NibbleStatus (*NibbleRhs)(void *ctx, double t, const double *y, double *dydt, NibbleReport *r);
typedef NibbleStatus (*NibbleJacobian)(void *ctx, double t, const double *y, double *jacobian,
                                       NibbleReport *r);

typedef struct {
    size_t n;
    NibbleRhs rhs;
    NibbleJacobian jacobian; /* NULL: forward differences, as integrate.finite_difference_jacobian */
    void *ctx;
} NibbleOde;

/* Python's defaults of trbdf2_step / advance. */
#define NIBBLE_TRBDF2_TOL 1e-10
#define NIBBLE_TRBDF2_MAX_ITER 25

/* Beyond this many substeps a communication step is refused rather than run for long. The runtime
 * refuses a step first beyond the unit's declared max_substeps (100, fmus/common/contract.md); this
 * backstop keeps a unit's step within ~0.1 s (native, ~10 us per substep) even without that check. */
#define NIBBLE_MAX_SUBSTEPS 1e4

/* Number of equal substeps no longer than max_substep in dt: max(1, ceil(dt / max_substep - 1e-9)),
 * or -1 beyond NIBBLE_MAX_SUBSTEPS. */
long nibble_substep_count(double dt, double max_substep);

/* Forward-difference Jacobian of f at (t, x) given fx = f(t, x). */
NibbleStatus nibble_finite_difference_jacobian(const NibbleOde *ode, double t, const double *x,
                                               const double *fx, double *jacobian, NibbleReport *r);

/* One TR-BDF2 step of size h from (t, x); x is replaced by the state at t + h. */
NibbleStatus nibble_trbdf2_step(const NibbleOde *ode, double t, double *x, double h, double tol, int max_iter,
                                NibbleReport *r);

/* integrate.advance: from t to t + dt in equal TR-BDF2 substeps no longer than max_substep. */
NibbleStatus nibble_trbdf2_advance(const NibbleOde *ode, double t, double *x, double dt, double max_substep,
                                   double tol, NibbleReport *r);

/* A Rosenbrock-W problem: f, the factorised Newton matrix I - gamma h W for a substep, and the
 * projection onto the constraint manifold applied after each substep. */
typedef struct {
    size_t n;
    NibbleRhs rhs;
    NibbleStatus (*newton_matrix)(void *ctx, double h, double t, const double *x, const NibbleLu **lu,
                                  NibbleReport *r);
    NibbleStatus (*project)(void *ctx, double *x, NibbleReport *r);
    void *ctx;
    const char *label; /* names the unit in the non-finite-state message */
} NibbleRosenbrockW;

/* ROS2 substeps of at most max_substep over dt (each followed by the projection); x in place. */
NibbleStatus nibble_ros2_advance(const NibbleRosenbrockW *problem, double t, double *x, double dt,
                                 double max_substep, NibbleReport *r);

#endif /* NIBBLE_INTEGRATE_H */
