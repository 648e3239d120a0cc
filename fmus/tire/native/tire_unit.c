/* Native Tire unit: the glue of fmus/tire/equations.py around the generated equations.
 *
 * Everything physical comes from tire_equations.c (generated from fmus/tire/derive.py); this file
 * only does what TireModel does around it, in the same floating-point order:
 *   - the model constants: parameter names mapped onto the derivation's constants, inactive
 *     Maxwell elements left out, the lateral constants (generated tire_lateral_constants), and
 *     the force-variation source amplitudes from the fixed-hub transfer at the uniformity-machine
 *     speed (TireModel.uniformity_transfer);
 *   - the hub path within a step: the held hub inputs (x, v, a) define the quadratic the hub
 *     follows (or, with hub_held_over_step, the hub stands at its input position), the toe moves
 *     at the held toe rate, and outputs are evaluated where the step ends (state hub_input_age);
 *     with hub_inputs_at_step_end the path runs backward from the held inputs (read as the end);
 *   - the step: TR-BDF2 on the 14 states other than the mean spin angle, which advances exactly.
 */
#include <math.h>
#include <string.h>

#include "nibble_integrate.h"
#include "tire_model.h"

/* --- model constants ------------------------------------------------------------------------------- */

/* A Maxwell element with zero spring or zero damper transmits no force: leave it out. */
static void set_maxwell(double *par, int gain, int rate, double k, double c)
{
    const int active = k > 0.0 && c > 0.0;
    par[gain] = active ? k : 0.0;
    par[rate] = active ? k / c : 0.0;
}

static NibbleStatus tire_check_parameters(void *model, const NibbleParameters *p, NibbleReport *r)
{
    TireModel *m = model;
    const double *v = p->real;
    double *par = m->eq.par;
#define COPY_PARAMETER(name) par[TIRE_EQ_PAR_##name] = v[TIRE_PR_##name];
    TIRE_EQ_PAR_FROM_PARAMETERS(COPY_PARAMETER)
#undef COPY_PARAMETER
    par[TIRE_EQ_PAR_m] = v[TIRE_PR_imbalance_mass];
    par[TIRE_EQ_PAR_theta_m] = v[TIRE_PR_imbalance_angle];
    par[TIRE_EQ_PAR_mw] = v[TIRE_PR_counterbalance_mass];
    par[TIRE_EQ_PAR_theta_mw] = v[TIRE_PR_counterbalance_angle];
    par[TIRE_EQ_PAR_A_RO] = v[TIRE_PR_runout_amplitude];
    par[TIRE_EQ_PAR_alpha_RO] = v[TIRE_PR_runout_phase];
    par[TIRE_EQ_PAR_eps_kz] = v[TIRE_PR_radial_stiffness_variation];
    par[TIRE_EQ_PAR_theta_kz] = v[TIRE_PR_radial_stiffness_phase];
    par[TIRE_EQ_PAR_Sx] = par[TIRE_EQ_PAR_phase_Sx] = par[TIRE_EQ_PAR_Sz] = par[TIRE_EQ_PAR_phase_Sz] = 0.0;
    /* the constants of the lateral force and contact moment (TireModel._lateral_constants) */
    double lateral_parameters[TIRE_EQ_LATP_COUNT], lateral[TIRE_EQ_LAT_COUNT];
#define COPY_REAL(name) lateral_parameters[TIRE_EQ_LATP_##name] = v[TIRE_PR_##name];
#define COPY_BOOLEAN(name) lateral_parameters[TIRE_EQ_LATP_##name] = p->boolean[TIRE_PB_##name] ? 1.0 : 0.0;
    TIRE_EQ_LATP_FROM_REAL_PARAMETERS(COPY_REAL)
    TIRE_EQ_LATP_FROM_BOOLEAN_PARAMETERS(COPY_BOOLEAN)
#undef COPY_REAL
#undef COPY_BOOLEAN
    tire_lateral_constants(lateral_parameters, lateral);
#define COPY_LATERAL(name) par[TIRE_EQ_PAR_##name] = lateral[TIRE_EQ_LAT_##name];
    TIRE_EQ_LAT_TO_PAR(COPY_LATERAL)
#undef COPY_LATERAL
    set_maxwell(par, TIRE_EQ_PAR_g1x, TIRE_EQ_PAR_r1x, v[TIRE_PR_k1x], v[TIRE_PR_c1x]);
    set_maxwell(par, TIRE_EQ_PAR_g2x, TIRE_EQ_PAR_r2x, v[TIRE_PR_k2x], v[TIRE_PR_c2x]);
    set_maxwell(par, TIRE_EQ_PAR_g1z, TIRE_EQ_PAR_r1z, v[TIRE_PR_k1z], v[TIRE_PR_c1z]);
    set_maxwell(par, TIRE_EQ_PAR_g2z, TIRE_EQ_PAR_r2z, v[TIRE_PR_k2z], v[TIRE_PR_c2z]);
    set_maxwell(par, TIRE_EQ_PAR_g1theta, TIRE_EQ_PAR_r1theta, v[TIRE_PR_k1theta], v[TIRE_PR_c1theta]);
    set_maxwell(par, TIRE_EQ_PAR_g2theta, TIRE_EQ_PAR_r2theta, v[TIRE_PR_k2theta], v[TIRE_PR_c2theta]);
    /* Force-variation source amplitudes from the fixed-hub transfer at the measuring speed. */
    NibbleComplex h_x, h_z;
    const double omega_ref = v[TIRE_PR_uniformity_speed] / v[TIRE_PR_R];
    NibbleStatus status = tire_uniformity_transfer(par, omega_ref, &h_x, &h_z, r);
    if (status != NIBBLE_OK)
        return status;
    par[TIRE_EQ_PAR_Sx] = 0.5 * v[TIRE_PR_T1H] / hypot(h_x.re, h_x.im); /* cabs and carg */
    par[TIRE_EQ_PAR_phase_Sx] = v[TIRE_PR_T1H_phase] - atan2(h_x.im, h_x.re);
    par[TIRE_EQ_PAR_Sz] = 0.5 * v[TIRE_PR_R1H] / hypot(h_z.re, h_z.im);
    par[TIRE_EQ_PAR_phase_Sz] = v[TIRE_PR_R1H_phase] - atan2(h_z.im, h_z.re);
    prepare_constants(&m->eq);
    m->R = v[TIRE_PR_R];
    m->kz = v[TIRE_PR_kz];
    m->kT = v[TIRE_PR_kT];
    m->hub_held = p->boolean[TIRE_PB_hub_held_over_step];
    m->hub_at_end = p->boolean[TIRE_PB_hub_inputs_at_step_end];
    m->max_substep = v[TIRE_PR_max_substep];
    return NIBBLE_OK;
}

/* --- hub kinematics --------------------------------------------------------------------------------- */

/* Hub kinematics `age` seconds after the held inputs were sampled (TireModel._hub); with
 * hub_held_over_step the hub stands at its input position (velocity and acceleration zero). */
static void hub_kinematics(const TireModel *m, const double *u, double age, double *hub)
{
    if (m->hub_held) {
        hub[TIRE_EQ_HUB_x_H] = u[TIRE_U_x_hub];
        hub[TIRE_EQ_HUB_z_H] = u[TIRE_U_z_hub];
        hub[TIRE_EQ_HUB_vx_H] = hub[TIRE_EQ_HUB_vz_H] = hub[TIRE_EQ_HUB_ax_H] = hub[TIRE_EQ_HUB_az_H] = 0.0;
    } else {
        const double ax_H = u[TIRE_U_ax_hub], az_H = u[TIRE_U_az_hub];
        hub[TIRE_EQ_HUB_vx_H] = u[TIRE_U_vx_hub] + age * ax_H;
        hub[TIRE_EQ_HUB_vz_H] = u[TIRE_U_vz_hub] + age * az_H;
        hub[TIRE_EQ_HUB_x_H] = u[TIRE_U_x_hub] + age * (u[TIRE_U_vx_hub] + 0.5 * age * ax_H);
        hub[TIRE_EQ_HUB_z_H] = u[TIRE_U_z_hub] + age * (u[TIRE_U_vz_hub] + 0.5 * age * az_H);
        hub[TIRE_EQ_HUB_ax_H] = ax_H;
        hub[TIRE_EQ_HUB_az_H] = az_H;
    }
    hub[TIRE_EQ_HUB_Omega0] = u[TIRE_U_speed] / m->R;
    hub[TIRE_EQ_HUB_toe] = u[TIRE_U_toe] + age * u[TIRE_U_toe_rate];
    hub[TIRE_EQ_HUB_toe_rate] = u[TIRE_U_toe_rate];
    hub[TIRE_EQ_HUB_vy_contact] = u[TIRE_U_vy_contact];
}

/* --- UnitModel interface ------------------------------------------------------------------------------ */

/* Static equilibrium of the uniform tire at the given hub position: the ring rolled with the hub
 * (u_x = 0), rates and Maxwell forces zero, the radial springs in series; the lagged slip angle
 * the steady slip of a wheel at rest on its path (vy_contact = 0). */
static NibbleStatus tire_initial_state(void *model, double t0, const double *u, double *x, NibbleReport *r)
{
    (void)t0;
    (void)r;
    const TireModel *m = model;
    memset(x, 0, TIRE_X_COUNT * sizeof(double));
    const double rolled = u[TIRE_U_x_hub] / m->R;
    x[TIRE_X_phi_H] = rolled;
    x[TIRE_X_phi_T] = rolled;
    x[TIRE_X_u_z] = -m->kT * u[TIRE_U_z_hub] / (m->kz + m->kT);
    x[TIRE_X_slip_angle_lagged] = u[TIRE_U_toe];
    return NIBBLE_OK;
}

/* The hub kinematics age seconds after the inputs were sampled and the equations' dx/dt there
 * (the runtime checked the inputs against their declared limits). */
static NibbleStatus rates_at(const TireModel *m, const double *x, const double *u, double age, double *hub,
                             double *dxdt, NibbleReport *r)
{
    (void)r;
    hub_kinematics(m, u, age, hub);
    rhs(&m->eq, x, hub, dxdt);
    return NIBBLE_OK;
}

static NibbleStatus tire_derivatives(void *model, double t, const double *x, const double *u, double *dxdt,
                                     NibbleReport *r)
{
    (void)t;
    double hub[TIRE_EQ_HUB_COUNT];
    NibbleStatus status = rates_at(model, x, u, 0.0, hub, dxdt, r);
    dxdt[TIRE_X_hub_input_age] = 0.0; /* the monolithic solver uses current hub inputs */
    return status;
}

static void tire_resample(const void *model, double *x)
{
    (void)model;
    x[TIRE_X_hub_input_age] = 0.0; /* new hub inputs are samples of now: the held path restarts */
}

/* Outputs at x, with the hub where the last step moved it (x[hub_input_age] after sampling). */
static NibbleStatus tire_outputs(void *model, double t, const double *x, const double *u, double *y,
                                 NibbleReport *r)
{
    (void)t;
    const TireModel *m = model;
    double hub[TIRE_EQ_HUB_COUNT], dxdt[N_EQ], o[TIRE_EQ_OUT_COUNT];
    NibbleStatus status = rates_at(m, x, u, x[TIRE_X_hub_input_age], hub, dxdt, r);
    if (status != NIBBLE_OK)
        return status;
    hub_outputs(&m->eq, x, hub, dxdt[TIRE_EQ_X_phi_H_rate], o);
    y[TIRE_Y_Fx_hub] = o[TIRE_EQ_OUT_Fx_sidewall] + o[TIRE_EQ_OUT_Fx_counterbalance];
    y[TIRE_Y_Fz_hub] = o[TIRE_EQ_OUT_Fz_sidewall] + o[TIRE_EQ_OUT_Fz_counterbalance];
    y[TIRE_Y_wheel_angle] = x[TIRE_X_spin_angle] + x[TIRE_X_phi_H];
    y[TIRE_Y_spin_rate] = hub[TIRE_EQ_HUB_Omega0] + x[TIRE_X_phi_H_rate];
#define FROM_EQUATIONS(name) y[TIRE_Y_##name] = o[TIRE_EQ_OUT_##name];
    TIRE_EQ_OUT_FMU_OUTPUTS(FROM_EQUATIONS) /* u_x, the parts of the hub forces, Fy and Mz at the contact */
#undef FROM_EQUATIONS
    return NIBBLE_OK;
}

/* --- the step ---------------------------------------------------------------------------------------- */

/* The held hub path and the exactly advancing spin angle over one communication step. */
typedef struct {
    const TireModel *model;
    double t;     /* start of the communication step */
    double spin0; /* spin angle at t */
    double hub0[TIRE_EQ_HUB_COUNT];
    double shift; /* where the path's s = 0 lies: 0, or dt with hub_inputs_at_step_end */
} TireStep;

/* State of the equations at time t_: the spin angle from the exact advance, the others from y;
 * returns the step (the context of the implicit stages). */
static const TireStep *full_state(const void *ctx, double t_, const double *y, double *x, double *hub)
{
    const TireStep *s = ctx;
    const double time_in_step = t_ - s->t;
    const double time_since = time_in_step - s->shift; /* on the hub path, from its sample */
    const double *h = s->hub0;
    const double omega0 = h[TIRE_EQ_HUB_Omega0];
    x[0] = s->spin0 + omega0 * time_in_step;
    memcpy(x + 1, y, N_IMPLICIT * sizeof(double));
    hub[TIRE_EQ_HUB_x_H] = h[TIRE_EQ_HUB_x_H] + time_since * (h[TIRE_EQ_HUB_vx_H] + 0.5 * time_since * h[TIRE_EQ_HUB_ax_H]);
    hub[TIRE_EQ_HUB_z_H] = h[TIRE_EQ_HUB_z_H] + time_since * (h[TIRE_EQ_HUB_vz_H] + 0.5 * time_since * h[TIRE_EQ_HUB_az_H]);
    hub[TIRE_EQ_HUB_vx_H] = h[TIRE_EQ_HUB_vx_H] + time_since * h[TIRE_EQ_HUB_ax_H];
    hub[TIRE_EQ_HUB_vz_H] = h[TIRE_EQ_HUB_vz_H] + time_since * h[TIRE_EQ_HUB_az_H];
    hub[TIRE_EQ_HUB_ax_H] = h[TIRE_EQ_HUB_ax_H];
    hub[TIRE_EQ_HUB_az_H] = h[TIRE_EQ_HUB_az_H];
    hub[TIRE_EQ_HUB_Omega0] = omega0;
    hub[TIRE_EQ_HUB_toe] = h[TIRE_EQ_HUB_toe] + time_since * h[TIRE_EQ_HUB_toe_rate];
    hub[TIRE_EQ_HUB_toe_rate] = h[TIRE_EQ_HUB_toe_rate];
    hub[TIRE_EQ_HUB_vy_contact] = h[TIRE_EQ_HUB_vy_contact];
    return s;
}

static NibbleStatus implicit_rhs(void *ctx, double t_, const double *y, double *dydt, NibbleReport *r)
{
    (void)r;
    double x[N_EQ], hub[TIRE_EQ_HUB_COUNT], dxdt[N_EQ];
    const TireStep *s = full_state(ctx, t_, y, x, hub);
    rhs(&s->model->eq, x, hub, dxdt);
    memcpy(dydt, dxdt + 1, N_IMPLICIT * sizeof(double));
    return NIBBLE_OK;
}

static NibbleStatus implicit_jacobian(void *ctx, double t_, const double *y, double *jacobian, NibbleReport *r)
{
    (void)r;
    memset(jacobian, 0, N_IMPLICIT * N_IMPLICIT * sizeof(double)); /* the entries below are the nonzeros */
    double x[N_EQ], hub[TIRE_EQ_HUB_COUNT], entries[TIRE_EQ_JACOBIAN_COUNT];
    const TireStep *s = full_state(ctx, t_, y, x, hub);
    jacobian_entries(&s->model->eq, x, hub, entries);
    for (int k = 0; k < TIRE_EQ_JACOBIAN_COUNT; ++k) { /* without the spin angle's row and column */
        const int row = tire_jacobian_rows[k], col = tire_jacobian_cols[k];
        if (row != 0 && col != 0)
            jacobian[(row - 1) * N_IMPLICIT + (col - 1)] = entries[k];
    }
    return NIBBLE_OK;
}

/* TireModel.step: the held hub inputs are the hub's position, velocity and acceleration at t; over
 * the step the hub moves on the quadratic they define. The mean spin angle advances exactly
 * (Omega0 is held), so it enters the implicit stages as a known function of time. */
static NibbleStatus tire_step(void *model, double t, const double *x, const double *u, double dt, double *x_new,
                              NibbleReport *r)
{
    const TireModel *m = model;
    TireStep s = {m, t, x[TIRE_X_spin_angle], {0.0}, m->hub_at_end ? dt : 0.0};
    hub_kinematics(m, u, 0.0, s.hub0);
    NibbleOde ode = {N_IMPLICIT, implicit_rhs, implicit_jacobian, &s};
    double y[N_IMPLICIT];
    memcpy(y, x + 1, sizeof y);
    NibbleStatus status = nibble_trbdf2_advance(&ode, t, y, dt, m->max_substep, NEWTON_TOL, r);
    if (status != NIBBLE_OK)
        return status;
    x_new[TIRE_X_spin_angle] = s.spin0 + s.hub0[TIRE_EQ_HUB_Omega0] * dt;
    memcpy(x_new + 1, y, sizeof y);
    x_new[TIRE_X_hub_input_age] = dt - s.shift;
    return NIBBLE_OK;
}

const NibbleUnitCode tire_code = {
    sizeof(TireModel), tire_check_parameters, NULL, tire_initial_state, tire_derivatives,
    tire_outputs,      tire_step,             tire_resample,
};
