/* Native Suspension unit: the glue of fmus/suspension/equations.py around the generated equations.
 *
 * The inertia, constraint and force-element terms come from suspension_equations.c (generated
 * from fmus/suspension/derive.py). This file does what SuspensionModel does with them, in the
 * same order of operations:
 *   - the design point: the three constraints solved for alpha_uca, theta, phi (Newton);
 *   - the wheel assembly's diametral inertia from It, and the runtime parameter vector, with the
 *     App. C switches (no wheel assembly, Fy at the wheel centre, the vector damper);
 *   - the spring free length, bushing preloads and tie-rod static force that make the design
 *     point an equilibrium (one 7x7 linear system), or with free_lengths_as_given
 *     the static equilibrium of the printed free lengths (Newton, finite-difference Jacobian);
 *   - the index-1 (KKT) accelerations, with a fourth constraint psi = const for lock_toe;
 *   - W, the central-difference Jacobian of the derivatives at the design point, and ROS2
 *     substeps each followed by the projection onto the constraint manifold.
 */
#include "suspension_model.h"

/* --- accelerations (the index-1 system) ------------------------------------------------------------- */

/* Solve the KKT system K [qdd; lambda] = b (10 x 10), bordered by psi = const when the toe is
 * locked (SuspensionModel._solve_kkt); sol gets 10 or 11 values. */
static NibbleStatus solve_kkt(const SuspensionModel *m, const double *K, const double *b, double *sol,
                              NibbleReport *r)
{
    const int n = m->lock_toe ? NQ + NC + 1 : NQ + NC;
    double a[(NQ + NC + 1) * (NQ + NC + 1)] = {0.0};
    for (int i = 0; i < NQ + NC; ++i) {
        for (int j = 0; j < NQ + NC; ++j)
            a[i * n + j] = K[i * (NQ + NC) + j];
        sol[i] = b[i];
    }
    if (m->lock_toe) { /* fourth constraint psi = const (gamma 0); its multiplier the held moment */
        a[PSI * n + NQ + NC] = -1.0;
        a[(NQ + NC) * n + PSI] = 1.0;
        sol[NQ + NC] = 0.0;
    }
    if (nibble_solve((size_t)n, a, sol) != 0)
        return nibble_report(r, NIBBLE_STEP_FAILED, "singular suspension KKT matrix (locked geometry?)");
    return NIBBLE_OK;
}

static NibbleStatus suspension_rates(const SuspensionModel *m, const double *x, const double *u_eq, double *dxdt,
                                     NibbleReport *r)
{
    double K[(NQ + NC) * (NQ + NC)], b[NQ + NC], sol[NQ + NC + 1];
    suspension_kkt_system(x, x + NQ, u_eq, m->P, K, b);
    NibbleStatus status = solve_kkt(m, K, b, sol, r);
    if (status != NIBBLE_OK)
        return status;
    memcpy(dxdt, x + NQ, NQ * sizeof(double));
    memcpy(dxdt + NQ, sol, NQ * sizeof(double));
    return NIBBLE_OK;
}

NibbleStatus suspension_rates_jacobian(const SuspensionModel *m, const double *x, const double *u_eq, double *J,
                                       NibbleReport *r)
{
    double xp[NX], xm[NX], fp[NX], fm[NX];
    for (int i = 0; i < NX; ++i) {
        const double h = 1e-7 * (fabs(x[i]) > 1.0 ? fabs(x[i]) : 1.0);
        memcpy(xp, x, sizeof xp);
        memcpy(xm, x, sizeof xm);
        xp[i] += h;
        xm[i] -= h;
        NibbleStatus status = suspension_rates(m, xp, u_eq, fp, r);
        if (status == NIBBLE_OK)
            status = suspension_rates(m, xm, u_eq, fm, r);
        if (status != NIBBLE_OK)
            return status;
        for (int k = 0; k < NX; ++k)
            J[k * NX + i] = (fp[k] - fm[k]) / (2 * h);
    }
    return NIBBLE_OK;
}

/* --- FMU-facing functions -------------------------------------------------------------------------- */

/* The static design equilibrium (consistent: constraints and their derivatives are zero). */
static NibbleStatus suspension_initial_state(void *model, double t0, const double *u, double *x, NibbleReport *r)
{
    (void)t0;
    (void)u;
    (void)r;
    const SuspensionModel *m = model;
    memcpy(x, m->x_rest, NX * sizeof(double));
    return NIBBLE_OK;
}

static NibbleStatus suspension_derivatives(void *model, double t, const double *x, const double *u, double *dxdt,
                                           NibbleReport *r)
{
    (void)t;
    double u_eq[SUSPENSION_EQ_U_COUNT];
    equation_inputs(u, u_eq);
    return suspension_rates(model, x, u_eq, dxdt, r);
}

/* Positions and velocities back on the constraint manifold, minimum-norm corrections
 * (SuspensionModel.project: Gauss-Newton; from a residual below 1e-9 m one correction leaves
 * ~1e-18 m, so the usual case costs one constraint evaluation). */
static NibbleStatus project(void *ctx, double *x, NibbleReport *r)
{
    const SuspensionModel *m = ((const void *const *)ctx)[0];
    const int nc = m->lock_toe ? NC + 1 : NC;
    double c[NC + 1], A[(NC + 1) * NQ] = {0.0}, AAt[(NC + 1) * (NC + 1)], w[NC + 1], correction[NQ];
    double *q = x, *qd = x + NQ;
    for (int iteration = 0; iteration < 8; ++iteration) {
        suspension_constraint_position(q, m->P, c, A);
        if (m->lock_toe) {
            for (int j = 0; j < NQ; ++j)
                A[NC * NQ + j] = j == PSI ? 1.0 : 0.0;
            c[NC] = q[PSI] - m->q_rest[PSI];
        }
        const double err = max_abs(c, nc);
        if (err < PROJECTION_TOL)
            break;
        for (int i = 0; i < nc; ++i)
            for (int k = 0; k < nc; ++k)
                AAt[i * nc + k] = dot(A + i * NQ, A + k * NQ, NQ);
        memcpy(w, c, nc * sizeof(double));
        if (nibble_solve((size_t)nc, AAt, w) != 0)
            return nibble_report(r, NIBBLE_STEP_FAILED, "singular constraint Jacobian in the projection");
        transpose_times(A, nc, NQ, w, correction);
        for (int j = 0; j < NQ; ++j)
            q[j] -= correction[j];
        if (err < 1e-9)
            break;
    }
    for (int i = 0; i < nc; ++i)
        for (int k = 0; k < nc; ++k)
            AAt[i * nc + k] = dot(A + i * NQ, A + k * NQ, NQ);
    times(A, nc, NQ, qd, w);
    if (nibble_solve((size_t)nc, AAt, w) != 0)
        return nibble_report(r, NIBBLE_STEP_FAILED, "singular constraint Jacobian in the projection");
    transpose_times(A, nc, NQ, w, correction);
    for (int j = 0; j < NQ; ++j)
        qd[j] -= correction[j];
    return NIBBLE_OK;
}

/* ROS2 callbacks: ctx is {model, u_eq}. */
static NibbleStatus ros2_rhs(void *ctx, double t, const double *x, double *dxdt, NibbleReport *r)
{
    (void)t;
    void *const *c = ctx;
    return suspension_rates(c[0], x, c[1], dxdt, r);
}

/* LU of I - gamma h W; W is the design-point Jacobian unless x is far from the design point. */
static NibbleStatus newton_matrix(void *ctx, double h, double t, const double *x, const NibbleLu **lu,
                                  NibbleReport *r)
{
    (void)t;
    void *const *c = ctx;
    SuspensionModel *m = c[0];
    double distance[NQ], W[NX * NX], a[NX * NX];
    for (int i = 0; i < NQ; ++i)
        distance[i] = x[i] - m->q_rest[i];
    const int near_design = max_abs(distance, NQ) < W_REFRESH_DISTANCE;
    if (near_design && m->lu_rest_valid && m->lu_rest_h == h) {
        *lu = &m->lu_rest; /* a pure function of the parameters and h */
        return NIBBLE_OK;
    }
    if (!near_design) {
        NibbleStatus status = suspension_rates_jacobian(m, x, c[1], W, r);
        if (status != NIBBLE_OK)
            return status;
    }
    const double *w = near_design ? m->W_rest : W;
    const double gh = ROS_GAMMA * h;
    for (int i = 0; i < NX; ++i)
        for (int k = 0; k < NX; ++k)
            a[i * NX + k] = (i == k ? 1.0 : 0.0) - gh * w[i * NX + k];
    NibbleLu *target = near_design ? &m->lu_rest : &m->lu_current;
    if (nibble_lu_factor(target, NX, a) != 0)
        return nibble_report(r, NIBBLE_STEP_FAILED, "singular suspension Newton matrix");
    if (near_design) {
        m->lu_rest_valid = 1;
        m->lu_rest_h = h;
    }
    *lu = target;
    return NIBBLE_OK;
}

/* ROS2 (Rosenbrock-W) substeps of at most max_substep, each followed by the projection. */
static NibbleStatus suspension_step(void *model, double t, const double *x, const double *u, double dt,
                                    double *x_new, NibbleReport *r)
{
    SuspensionModel *m = model;
    double u_eq[SUSPENSION_EQ_U_COUNT];
    equation_inputs(u, u_eq);
    void *ctx[2] = {m, u_eq};
    NibbleRosenbrockW problem = {NX, ros2_rhs, newton_matrix, project, ctx, "suspension"};
    memcpy(x_new, x, NX * sizeof(double));
    return nibble_ros2_advance(&problem, t, x_new, dt, m->max_substep, r);
}

static NibbleStatus suspension_outputs(void *model, double t, const double *x, const double *u, double *y,
                                       NibbleReport *r)
{
    (void)t;
    const SuspensionModel *m = model;
    const double *q = x, *qd = x + NQ;
    double u_eq[SUSPENSION_EQ_U_COUNT];
    double K[(NQ + NC) * (NQ + NC)], b[NQ + NC], r_wc[3], J_wc[2 * NQ], a_bias[2], toe[1], toe_grad[NQ];
    double tension[1], e[3], spring_tension[1], c[NC], v_cp[3], sol[NQ + NC + 1], v_wc[2], a_wc[2];
    equation_inputs(u, u_eq);
    suspension_output_terms(q, qd, u_eq, m->P, K, b, r_wc, J_wc, a_bias, toe, toe_grad, tension, e,
                            spring_tension, c, v_cp);
    double strut_force = -spring_tension[0];
    if (m->appendix_c_damper) { /* the vector damper's component along the strut */
        double r_wc_[3], J_wc_[3 * NQ], a_bias_[3], J_cp[3 * NQ], r_tr[3], J_tr[3 * NQ], r_sm[3], J_sm[3 * NQ];
        double toe_[1], toe_grad_[NQ], d_sp[3], v_sm[3];
        suspension_points(q, qd, m->P, r_wc_, J_wc_, a_bias_, J_cp, r_tr, J_tr, r_sm, J_sm, toe_, toe_grad_);
        for (int i = 0; i < 3; ++i)
            d_sp[i] = r_sm[i] - m->CHM[i];
        times(J_sm, 3, NQ, qd, v_sm);
        strut_force -= m->Csp * dot(d_sp, v_sm, 3) / norm3(d_sp);
    }
    NibbleStatus status = solve_kkt(m, K, b, sol, r);
    if (status != NIBBLE_OK)
        return status;
    times(J_wc, 2, NQ, qd, v_wc); /* X and Z components */
    times(J_wc, 2, NQ, sol, a_wc);
    a_wc[0] += a_bias[0];
    a_wc[1] += a_bias[1];
    /* the tie rod pulls the rack towards its outer joint: force on the rack = tension * e */
    y[SUSPENSION_Y_x_hub] = r_wc[0] - m->r_wc_rest[0];
    y[SUSPENSION_Y_z_hub] = r_wc[2] - m->r_wc_rest[2];
    y[SUSPENSION_Y_vx_hub] = v_wc[0];
    y[SUSPENSION_Y_vz_hub] = v_wc[1];
    y[SUSPENSION_Y_ax_hub] = a_wc[0];
    y[SUSPENSION_Y_az_hub] = a_wc[1];
    y[SUSPENSION_Y_toe] = toe[0];
    y[SUSPENSION_Y_toe_rate] = dot(toe_grad, qd, NQ);
    y[SUSPENSION_Y_vy_contact] = v_cp[1];
    y[SUSPENSION_Y_F_tierod] = tension[0] - m->tr_reference_force;
    y[SUSPENSION_Y_F_rack] = tension[0] * e[1] - m->tr_reference_force * m->ey_rest;
    y[SUSPENSION_Y_F_tierod_static] = m->tr_reference_force;
    y[SUSPENSION_Y_F_spring] = strut_force;
    y[SUSPENSION_Y_camber] = q[SUSPENSION_EQ_Q_theta];
    y[SUSPENSION_Y_caster] = q[SUSPENSION_EQ_Q_phi];
    y[SUSPENSION_Y_constraint_residual] = sqrt(dot(c, c, NC));
#define FROM_COORDINATES(name) y[SUSPENSION_Y_##name] = q[SUSPENSION_EQ_Q_##name];
    SUSPENSION_EQ_Q_FMU_OUTPUTS(FROM_COORDINATES) /* the generalized coordinates */
#undef FROM_COORDINATES
    return NIBBLE_OK;
}

const NibbleUnitCode suspension_code = {
    sizeof(SuspensionModel), suspension_check_parameters, NULL,
    suspension_initial_state, suspension_derivatives, suspension_outputs,
    suspension_step, NULL,
};
