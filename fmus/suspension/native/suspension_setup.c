/* Native Suspension, set-up (see suspension_unit.c): the design point, the wheel inertia and the
 * runtime parameter vector, the free lengths and preloads, and W at the design point, from the
 * parameters, as SuspensionModel.__init__ and _setup do. */
#include "suspension_model.h"

/* --- set-up: design configuration, wheel inertia, static preloads, Newton matrix --------------------- */

/* P[ix], P[iy], P[iz] = v */
static void put3(double *P, int ix, int iy, int iz, const double *v)
{
    P[ix] = v[0];
    P[iy] = v[1];
    P[iz] = v[2];
}

/* The runtime parameter vector for the design rotation R0 (SuspensionModel._make_P). */
static NibbleStatus make_P(SuspensionModel *m, const double *R0, NibbleReport *r)
{
    double axle[3], contact[3], kingpin[3];
    for (int i = 0; i < 3; ++i) {
        axle[i] = R0[3 + i];                                 /* R0^T (0, 1, 0): the spin axis */
        contact[i] = m->Wf[i] + R0[6 + i] * -m->loaded_radius; /* wf + R0^T (0, 0, -loaded radius) */
    }
    double m_wheel = 0.0, i_diam = 0.0; /* App. C's T: UCA, LCA and spindle only */
    if (!m->appendix_c_kinetic_energy) {
        const double sp_uj_length = norm3(m->SP_uj);
        for (int i = 0; i < 3; ++i)
            kingpin[i] = m->SP_uj[i] / sp_uj_length;
        const double wf_along = dot(m->Wf, kingpin, 3);
        m_wheel = m->M_wheel;
        /* wheel centre distance^2 from the kingpin (numpy's scalar ** 2 is pow, as here) */
        const double d2 = dot(m->Wf, m->Wf, 3) - pow(wf_along, 2.0);
        /* diametral inertia of the wheel assembly such that its total inertia about the kingpin = It */
        i_diam = (m->It - m_wheel * d2) / (1.0 - pow(dot(axle, kingpin, 3), 2.0));
        if (i_diam <= 0.0)
            return nibble_invalid_value(r, "It", m->It, "> %.4g kg.m2 (wheel mass x kingpin offset^2)",
                                        m_wheel * d2);
    }
    double tensor[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            tensor[i * 3 + j] = m->I_sp[i * 3 + j] + i_diam * ((i == j ? 1.0 : 0.0) - axle[i] * axle[j]);
    double *P = m->P;
    put3(P, SUSPENSION_EQ_P_SP_cp_x, SUSPENSION_EQ_P_SP_cp_y, SUSPENSION_EQ_P_SP_cp_z, contact);
    /* where Fy_contact acts: the contact point, or the wheel centre as App. C has it */
    put3(P, SUSPENSION_EQ_P_SP_fy_x, SUSPENSION_EQ_P_SP_fy_y, SUSPENSION_EQ_P_SP_fy_z,
         m->appendix_c_lateral_force ? m->Wf : contact);
    put3(P, SUSPENSION_EQ_P_axle_x, SUSPENSION_EQ_P_axle_y, SUSPENSION_EQ_P_axle_z, axle);
    P[SUSPENSION_EQ_P_Ib_xx] = tensor[0];
    P[SUSPENSION_EQ_P_Ib_yy] = tensor[4];
    P[SUSPENSION_EQ_P_Ib_zz] = tensor[8];
    P[SUSPENSION_EQ_P_Ib_xy] = tensor[1];
    P[SUSPENSION_EQ_P_Ib_xz] = tensor[2];
    P[SUSPENSION_EQ_P_Ib_yz] = tensor[5];
    P[SUSPENSION_EQ_P_M_wheel] = m_wheel;
    P[SUSPENSION_EQ_P_spring_free] = m->spring_free;
    P[SUSPENSION_EQ_P_tr_free] = m->tr_free;
    P[SUSPENSION_EQ_P_F_uca0] = m->bushing_preload[0];
    P[SUSPENSION_EQ_P_F_lca0] = m->bushing_preload[1];
    return NIBBLE_OK;
}

/* Solve the constraints for alpha_uca, theta, phi with alpha_lca = DX = psi = 0 (_solve_design). */
static NibbleStatus solve_design(SuspensionModel *m, const double *p_real, double *q, NibbleReport *r)
{
    static const int free_coordinates[3] = {SUSPENSION_EQ_Q_alpha_uca, SUSPENSION_EQ_Q_theta,
                                            SUSPENSION_EQ_Q_phi};
    const double start[NQ] = {0.16, 0.0, 0.0, 0.0, 0.26, -0.11, 0.0};
    double c[NC], A[NC * NQ];
    memcpy(q, start, sizeof start);
    for (int iteration = 0; iteration < 50; ++iteration) {
        suspension_constraint_position(q, m->P, c, A);
        if (max_abs(c, NC) < 1e-15)
            break;
        double a[NC * NC], step[NC];
        for (int i = 0; i < NC; ++i) {
            for (int j = 0; j < 3; ++j)
                a[i * NC + j] = A[i * NQ + free_coordinates[j]];
            step[i] = c[i];
        }
        if (nibble_solve(NC, a, step) != 0)
            break;
        for (int j = 0; j < 3; ++j)
            q[free_coordinates[j]] -= step[j];
    }
    suspension_constraint_position(q, m->P, c, A);
    int finite = 1;
    for (int i = 0; i < NQ; ++i)
        finite &= isfinite(q[i]) != 0;
    if (!finite || !(max_abs(c, NC) <= 1e-12))
        return nibble_invalid_value(r, "UA_ref_z", p_real[SUSPENSION_PR_UA_ref_z],
                                    "a geometry whose joints can be assembled");
    return NIBBLE_OK;
}

/* Spring and tie-rod lengths and their gradients dl/dq at q (_force_directions). */
static void force_directions(const SuspensionModel *m, const double *q, double y_rack, double *l_sp,
                             double *dl_sp, double *l_tr, double *dl_tr, double *J_wc)
{
    const double qd0[NQ] = {0.0};
    double r_wc[3], a_bias[3], J_cp[3 * NQ], r_tr[3], J_tr[3 * NQ], r_sm[3], J_sm[3 * NQ], toe[1], toe_grad[NQ];
    suspension_points(q, qd0, m->P, r_wc, J_wc, a_bias, J_cp, r_tr, J_tr, r_sm, J_sm, toe, toe_grad);
    double d_sp[3], d_tr[3], e_sp[3], e_tr[3];
    const double inner[3] = {m->TR[0], m->TR[1] + y_rack, m->TR[2]};
    for (int i = 0; i < 3; ++i) {
        d_sp[i] = r_sm[i] - m->CHM[i];
        d_tr[i] = r_tr[i] - inner[i];
    }
    *l_sp = norm3(d_sp);
    *l_tr = norm3(d_tr);
    for (int i = 0; i < 3; ++i) {
        e_sp[i] = d_sp[i] / *l_sp;
        e_tr[i] = d_tr[i] / *l_tr;
    }
    transpose_times(J_sm, 3, NQ, e_sp, dl_sp);
    transpose_times(J_tr, 3, NQ, e_tr, dl_tr);
}

/* Spring free length, bushing preloads and tie-rod static force making q0 an equilibrium. */
static NibbleStatus solve_preloads(SuspensionModel *m, const double *Ksp_Ktr, const double *q0, NibbleReport *r)
{
    const double qd0[NQ] = {0.0};
    double M[NQ * NQ], h[NQ], Qg[NQ], c[NC], A[NC * NQ], J_wc[3 * NQ];
    double l_sp, dl_sp[NQ], l_tr, dl_tr[NQ];
    suspension_dynamics_terms(q0, qd0, m->P, M, h, Qg);
    suspension_constraint_position(q0, m->P, c, A);
    force_directions(m, q0, 0.0, &l_sp, dl_sp, &l_tr, dl_tr, J_wc);
    const double hub_force[3] = {m->static_u[SUSPENSION_EQ_U_Fx_hub], 0.0, m->static_u[SUSPENSION_EQ_U_Fz_hub]};
    double external[NQ], K[NQ * NQ], sol[NQ];
    transpose_times(J_wc, 3, NQ, hub_force, external);
    for (int i = 0; i < NQ; ++i) {
        sol[i] = -(Qg[i] + external[i]);
        /* unknowns: spring tension, UCA and LCA bushing preload, tie-rod tension, 3 multipliers */
        K[i * NQ + 0] = -dl_sp[i];
        K[i * NQ + 1] = i == SUSPENSION_EQ_Q_DX_uca ? 1.0 : 0.0;
        K[i * NQ + 2] = i == SUSPENSION_EQ_Q_DX_lca ? 1.0 : 0.0;
        K[i * NQ + 3] = -dl_tr[i];
        for (int k = 0; k < NC; ++k)
            K[i * NQ + 4 + k] = A[k * NQ + i];
    }
    if (nibble_solve(NQ, K, sol) != 0)
        return nibble_report(r, NIBBLE_INVALID, "the design point has no static equilibrium (singular preloads)");
    m->spring_free = l_sp - sol[0] / Ksp_Ktr[0];
    m->bushing_preload[0] = sol[1];
    m->bushing_preload[1] = sol[2];
    m->tr_preload = sol[3];
    m->tr_free = l_tr - sol[3] / Ksp_Ktr[1];
    return NIBBLE_OK;
}

/* Static equations (7 force balances with multipliers, 3 constraints) at z = [q, lambda]. */
static void static_residual(const SuspensionModel *m, const double *z, const double *u_eq, double q_hold,
                            double *res)
{
    const double qd0[NQ] = {0.0};
    double M[NQ * NQ], rhs[NQ], A[NC * NQ], gamma_[NC], c[NC], A2[NC * NQ], reaction[NQ];
    suspension_rhs_terms(z, qd0, u_eq, m->P, M, rhs, A, gamma_);
    suspension_constraint_position(z, m->P, c, A2);
    transpose_times(A, NC, NQ, z + NQ, reaction);
    for (int i = 0; i < NQ; ++i)
        res[i] = rhs[i] + reaction[i];
    if (m->lock_toe)
        res[PSI] = z[PSI] - q_hold; /* psi held: its reaction is whatever it must be */
    memcpy(res + NQ, c, sizeof c);
}

/* Static equilibrium under the inputs u_eq from q_guess (Newton, forward-difference Jacobian). */
static NibbleStatus static_equilibrium(const SuspensionModel *m, const double *u_eq, const double *q_guess,
                                       double tr_length, double *q, NibbleReport *r)
{
    enum { NZ = NQ + NC };
    const double q_hold = q_guess[PSI];
    double z[NZ] = {0.0}, res[NZ], res_i[NZ], J[NZ * NZ], zi[NZ];
    memcpy(z, q_guess, NQ * sizeof(double));
    for (int iteration = 0; iteration < 60; ++iteration) {
        static_residual(m, z, u_eq, q_hold, res);
        for (int i = 0; i < NZ; ++i) {
            const double dz = 1e-7 * (fabs(z[i]) > 1.0 ? fabs(z[i]) : 1.0);
            memcpy(zi, z, sizeof zi);
            zi[i] = z[i] + dz;
            static_residual(m, zi, u_eq, q_hold, res_i);
            for (int k = 0; k < NZ; ++k)
                J[k * NZ + i] = (res_i[k] - res[k]) / dz;
        }
        if (nibble_solve(NZ, J, res) != 0)
            break;
        for (int i = 0; i < NZ; ++i)
            z[i] = z[i] - res[i];
        if (max_abs(res, NQ) < 1e-13) {
            memcpy(q, z, NQ * sizeof(double));
            return NIBBLE_OK;
        }
    }
    return nibble_invalid_value(r, "tr_length", tr_length, "a free length with a static equilibrium");
}

/* The Python unit's cross-parameter checks (SuspensionModel.check_parameters). */
static NibbleStatus check_cross_parameters(const double *v, int appendix_c_kinetic_energy, NibbleReport *r)
{
    if (!appendix_c_kinetic_energy && !(v[SUSPENSION_PR_M_ring] < v[SUSPENSION_PR_M_T]))
        return nibble_invalid_value(r, "M_ring", v[SUSPENSION_PR_M_ring], "< M_T = %g kg", v[SUSPENSION_PR_M_T]);
    /* positive definite: Sylvester's criterion on the leading minors */
    const double xx = v[SUSPENSION_PR_Ixx_sp], yy = v[SUSPENSION_PR_Iyy_sp], zz = v[SUSPENSION_PR_Izz_sp];
    const double xy = v[SUSPENSION_PR_Ixy_sp], xz = v[SUSPENSION_PR_Ixz_sp], yz = v[SUSPENSION_PR_Iyz_sp];
    const double minor2 = xx * yy - xy * xy;
    const double det = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    if (!(xx > 0.0 && minor2 > 0.0 && det > 0.0))
        return nibble_invalid_value(r, "Ixy_sp", xy, "such that the spindle inertia tensor is positive definite");
    if (v[SUSPENSION_PR_SP_uj_x] == 0.0 && v[SUSPENSION_PR_SP_uj_y] == 0.0 && v[SUSPENSION_PR_SP_uj_z] == 0.0)
        return nibble_invalid_value(r, "SP_uj_z", v[SUSPENSION_PR_SP_uj_z], "nonzero (the kingpin needs two joints)");
    return NIBBLE_OK;
}

NibbleStatus suspension_check_parameters(void *model, const NibbleParameters *p, NibbleReport *r)
{
    SuspensionModel *m = model;
    const double *v = p->real;
    m->appendix_c_kinetic_energy = p->boolean[SUSPENSION_PB_appendix_c_kinetic_energy];
    m->appendix_c_lateral_force = p->boolean[SUSPENSION_PB_appendix_c_lateral_force];
    m->appendix_c_damper = p->boolean[SUSPENSION_PB_appendix_c_damper];
    NibbleStatus status = check_cross_parameters(v, m->appendix_c_kinetic_energy, r);
    if (status != NIBBLE_OK)
        return status;
#define COPY_PARAMETER(name) m->P[SUSPENSION_EQ_P_##name] = v[SUSPENSION_PR_##name];
    SUSPENSION_EQ_P_FROM_PARAMETERS(COPY_PARAMETER)
#undef COPY_PARAMETER
    /* one damper form or the other (derive.py): axial along the strut, or App. C's vector form */
    m->Csp = v[SUSPENSION_PR_Csp];
    m->P[SUSPENSION_EQ_P_Csp] = m->appendix_c_damper ? 0.0 : m->Csp;
    m->P[SUSPENSION_EQ_P_Csp_vector] = m->appendix_c_damper ? m->Csp : 0.0;
    const double TR[3] = {v[SUSPENSION_PR_TR_x], v[SUSPENSION_PR_TR_y], v[SUSPENSION_PR_TR_z]};
    const double CHM[3] = {v[SUSPENSION_PR_CHM_x], v[SUSPENSION_PR_CHM_y], v[SUSPENSION_PR_CHM_z]};
    const double Wf[3] = {v[SUSPENSION_PR_Wf_x], v[SUSPENSION_PR_Wf_y], v[SUSPENSION_PR_Wf_z]};
    const double SP_uj[3] = {v[SUSPENSION_PR_SP_uj_x], v[SUSPENSION_PR_SP_uj_y], v[SUSPENSION_PR_SP_uj_z]};
    const double I_sp[9] = {
        v[SUSPENSION_PR_Ixx_sp], v[SUSPENSION_PR_Ixy_sp], v[SUSPENSION_PR_Ixz_sp],
        v[SUSPENSION_PR_Ixy_sp], v[SUSPENSION_PR_Iyy_sp], v[SUSPENSION_PR_Iyz_sp],
        v[SUSPENSION_PR_Ixz_sp], v[SUSPENSION_PR_Iyz_sp], v[SUSPENSION_PR_Izz_sp],
    };
    memcpy(m->TR, TR, sizeof TR);
    memcpy(m->CHM, CHM, sizeof CHM);
    memcpy(m->Wf, Wf, sizeof Wf);
    memcpy(m->SP_uj, SP_uj, sizeof SP_uj);
    memcpy(m->I_sp, I_sp, sizeof I_sp);
    m->loaded_radius = v[SUSPENSION_PR_loaded_radius];
    m->It = v[SUSPENSION_PR_It];
    m->M_wheel = v[SUSPENSION_PR_M_T] - v[SUSPENSION_PR_M_ring];
    m->lock_toe = p->boolean[SUSPENSION_PB_lock_toe];
    m->free_lengths_from_equilibrium = !p->boolean[SUSPENSION_PB_free_lengths_as_given];
    m->max_substep = v[SUSPENSION_PR_max_substep];
    /* free lengths and preloads: provisional until the design equilibrium is solved */
    m->spring_free = v[SUSPENSION_PR_spring_free_length];
    m->tr_free = v[SUSPENSION_PR_tr_length];
    m->bushing_preload[0] = m->bushing_preload[1] = 0.0;
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    status = make_P(m, identity, r); /* provisional P (the axle and contact point need the design rotation) */
    double q0[NQ], R0[9];
    if (status == NIBBLE_OK)
        status = solve_design(m, v, q0, r);
    if (status != NIBBLE_OK)
        return status;
    rotation(q0, R0);
    if ((status = make_P(m, R0, r)) != NIBBLE_OK)
        return status;
    memcpy(m->q_design, q0, sizeof q0);
    memset(m->static_u, 0, sizeof m->static_u);
    m->static_u[SUSPENSION_EQ_U_Fz_hub] = v[SUSPENSION_PR_Fz_static];
    if (m->free_lengths_from_equilibrium) {
        const double stiffness[2] = {v[SUSPENSION_PR_Ksp], v[SUSPENSION_PR_Ktr]};
        if ((status = solve_preloads(m, stiffness, q0, r)) != NIBBLE_OK)
            return status;
        if ((status = make_P(m, R0, r)) != NIBBLE_OK)
            return status;
        memcpy(m->q_rest, q0, sizeof q0);
    } else {
        m->tr_preload = 0.0;
        status = static_equilibrium(m, m->static_u, q0, v[SUSPENSION_PR_tr_length], m->q_rest, r);
        if (status != NIBBLE_OK)
            return status;
    }
    const double qd0[NQ] = {0.0};
    double r_wc[3], J_wc[3 * NQ], a_bias[3], J_cp[3 * NQ], r_tr[3], J_tr[3 * NQ], r_sm[3], J_sm[3 * NQ];
    double toe[1], toe_grad[NQ], d_tr[3];
    suspension_points(m->q_rest, qd0, m->P, r_wc, J_wc, a_bias, J_cp, r_tr, J_tr, r_sm, J_sm, toe, toe_grad);
    memcpy(m->r_wc_rest, r_wc, sizeof r_wc);
    for (int i = 0; i < 3; ++i)
        d_tr[i] = r_tr[i] - m->TR[i];
    m->ey_rest = d_tr[1] / norm3(d_tr);
    /* tie-rod force reported relative to the preload that the other side balances */
    m->tr_reference_force = m->free_lengths_from_equilibrium ? m->tr_preload : 0.0;
    memcpy(m->x_rest, m->q_rest, sizeof m->q_rest);
    memset(m->x_rest + NQ, 0, NQ * sizeof(double));
    return suspension_rates_jacobian(m, m->x_rest, m->static_u, m->W_rest, r);
}
