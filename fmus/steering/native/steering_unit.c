/* Native Steering unit: the glue of fmus/steering/equations.py around the generated equations.
 *
 * The constants, right-hand side, Newton Jacobian and outputs come from steering_equations.c,
 * generated from fmus/steering/derive.py (the steering's equations, with the hydraulic assist,
 * the right-hand corner and the driver's hands), the per-call functions once for each friction
 * variant. This file does
 * what SteeringModel does around them: the cross-parameter check, the choice of the variant, the
 * Jacobian's constant part, the initial state, the substep grid and the retry of a substep whose
 * simplified Newton fails (a stick-to-slip switch inside it) in 8 shorter ones.
 */
#include <math.h>
#include <string.h>

#include "nibble_integrate.h"
#include "nibble_unit.h"
#include "steering_equations.h"
#include "steering_variables.h"

#define N_STATES STEERING_EQ_X_COUNT

/* x is the equations' state vector (SteeringModel.STATES) */
typedef char steering_states_match_the_derivation[((int)STEERING_X_COUNT == (int)N_STATES &&
                                                   (int)STEERING_X_F_rack_variance ==
                                                       (int)STEERING_EQ_X_F_rack_variance &&
                                                   (int)STEERING_X_assist_force_lagged ==
                                                       (int)STEERING_EQ_X_assist_force_lagged)
                                                      ? 1
                                                      : -1];

typedef void (*ConstantsFunction)(const double *restrict c, double *restrict constants);
typedef void (*PerCallFunction)(const double *restrict x, const double *restrict u, const double *restrict c,
                                const double *restrict constants, double *restrict out);

/* The functions of one friction variant (derive.VARIANTS, in the order of the constant variant). */
typedef struct {
    ConstantsFunction rhs_constants, jacobian_constants, outputs_constants;
    PerCallFunction rhs, jacobian, outputs;
} SteeringVariant;

#define STEERING_VARIANT(name)                                                                                 \
    {steering_rhs_##name##_constants, steering_jacobian_entries_##name##_constants,                           \
     steering_outputs_##name##_constants, steering_rhs_##name, steering_jacobian_entries_##name,              \
     steering_outputs_##name}
static const SteeringVariant VARIANTS[] = {
    STEERING_VARIANT(stick_slip),
    STEERING_VARIANT(empirical),
    STEERING_VARIANT(empirical_slip),
};
#undef STEERING_VARIANT

typedef struct {
    double c[STEERING_EQ_C_COUNT]; /* constants of the equations */
    const SteeringVariant *variant;
    double rhs_constants[STEERING_EQ_VARIANT_CONSTANT_COUNT];
    double jacobian_constants[STEERING_EQ_VARIANT_CONSTANT_COUNT];
    double output_constants[STEERING_EQ_VARIANT_CONSTANT_COUNT];
    double jacobian_constant[N_STATES * N_STATES]; /* the entries of the constants alone, the others 0 */
    double amplitude_start, max_substep;
} SteeringModel;

static NibbleStatus steering_check_parameters(void *model, const NibbleParameters *p, NibbleReport *r)
{
    SteeringModel *m = model;
    const double *v = p->real;
    /* SteeringModel.check_parameters: each parameter's own limits are checked by the runtime */
    if (!(v[STEERING_PR_fn_force_min] <= v[STEERING_PR_fn_force_max]))
        return nibble_invalid_value(r, "fn_force_max", v[STEERING_PR_fn_force_max], ">= fn_force_min = %g N",
                                    v[STEERING_PR_fn_force_min]);
    const double knee_force = v[STEERING_PR_B] * v[STEERING_PR_assist_linear_windup];
    if (!(v[STEERING_PR_assist_force_max] > knee_force))
        return nibble_invalid_value(r, "assist_force_max", v[STEERING_PR_assist_force_max],
                                    "> B * assist_linear_windup = %g N", knee_force);
    double parameters[STEERING_EQ_P_COUNT];
#define COPY_REAL(name) parameters[STEERING_EQ_P_##name] = v[STEERING_PR_##name];
#define COPY_INTEGER(name) parameters[STEERING_EQ_P_##name] = (double)p->integer[STEERING_PI_##name];
#define COPY_BOOLEAN(name) parameters[STEERING_EQ_P_##name] = p->boolean[STEERING_PB_##name] ? 1.0 : 0.0;
    STEERING_EQ_P_FROM_REAL_PARAMETERS(COPY_REAL)
    STEERING_EQ_P_FROM_INTEGER_PARAMETERS(COPY_INTEGER)
    STEERING_EQ_P_FROM_BOOLEAN_PARAMETERS(COPY_BOOLEAN)
#undef COPY_REAL
#undef COPY_INTEGER
#undef COPY_BOOLEAN
    steering_constants(parameters, m->c);
    m->variant = &VARIANTS[(int)m->c[STEERING_EQ_C_variant]];
    m->variant->rhs_constants(m->c, m->rhs_constants);
    m->variant->jacobian_constants(m->c, m->jacobian_constants);
    m->variant->outputs_constants(m->c, m->output_constants);
    double entries[STEERING_EQ_JACOBIAN_CONSTANT_COUNT];
    steering_jacobian_constant_entries(m->c, entries);
    memset(m->jacobian_constant, 0, sizeof m->jacobian_constant);
    for (int k = 0; k < STEERING_EQ_JACOBIAN_CONSTANT_COUNT; ++k)
        m->jacobian_constant[steering_jacobian_constant_rows[k] * N_STATES + steering_jacobian_constant_cols[k]] =
            entries[k];
    m->amplitude_start = v[STEERING_PR_F_rack_amplitude_start];
    m->max_substep = v[STEERING_PR_max_substep];
    return NIBBLE_OK;
}

/* At rest in the design position; the mean filter starts at the initial force (a constant force
 * is not vibration), the variance at the given amplitude estimate (A^2 / 2 of a sinusoid). */
static NibbleStatus steering_initial_state(void *model, double t0, const double *u, double *x, NibbleReport *r)
{
    (void)t0;
    (void)r;
    const SteeringModel *m = model;
    memset(x, 0, N_STATES * sizeof(double));
    x[STEERING_X_F_rack_mean] = u[STEERING_U_F_rack];
    x[STEERING_X_F_rack_variance] = 0.5 * pow(m->amplitude_start, 2.0);
    return NIBBLE_OK;
}

/* dx/dt and the Newton Jacobian with the force held: the ODE of one step */
typedef struct {
    const SteeringModel *model;
    double u[STEERING_EQ_U_COUNT];
} SteeringStep;

static NibbleStatus step_rhs(void *ctx, double t, const double *x, double *dxdt, NibbleReport *r)
{
    (void)t;
    (void)r;
    const SteeringStep *s = ctx;
    s->model->variant->rhs(x, s->u, s->model->c, s->model->rhs_constants, dxdt);
    return NIBBLE_OK;
}

static NibbleStatus step_jacobian(void *ctx, double t, const double *x, double *jacobian, NibbleReport *r)
{
    (void)t;
    (void)r;
    const SteeringStep *s = ctx;
    double entries[STEERING_EQ_JACOBIAN_COUNT];
    s->model->variant->jacobian(x, s->u, s->model->c, s->model->jacobian_constants, entries);
    memcpy(jacobian, s->model->jacobian_constant, sizeof s->model->jacobian_constant);
    for (int k = 0; k < STEERING_EQ_JACOBIAN_COUNT; ++k)
        jacobian[steering_jacobian_rows[k] * N_STATES + steering_jacobian_cols[k]] = entries[k];
    return NIBBLE_OK;
}

static NibbleStatus steering_derivatives(void *model, double t, const double *x, const double *u, double *dxdt,
                                         NibbleReport *r)
{
    SteeringStep s = {model, {u[STEERING_U_F_rack]}};
    return step_rhs(&s, t, x, dxdt, r);
}

static NibbleStatus steering_outputs_of(void *model, double t, const double *x, const double *u, double *y,
                                        NibbleReport *r)
{
    (void)t;
    (void)r;
    const SteeringModel *m = model;
    const double force[STEERING_EQ_U_COUNT] = {u[STEERING_U_F_rack]};
    double out[STEERING_EQ_OUT_COUNT];
    m->variant->outputs(x, force, m->c, m->output_constants, out);
    /* every output is a state or an output of the equations of the same name */
#define FROM_STATE(name) y[STEERING_Y_##name] = x[STEERING_X_##name];
#define FROM_EQUATIONS(name) y[STEERING_Y_##name] = out[STEERING_EQ_OUT_##name];
    STEERING_EQ_X_FMU_OUTPUTS(FROM_STATE)
    STEERING_EQ_OUT_FMU_OUTPUTS(FROM_EQUATIONS)
#undef FROM_STATE
#undef FROM_EQUATIONS
    return NIBBLE_OK;
}

/* SteeringModel.step: equal TR-BDF2 substeps no longer than max_substep; a substep whose
 * simplified Newton fails is redone from its start in 8 shorter ones. */
static NibbleStatus steering_step(void *model, double t, const double *x, const double *u, double dt,
                                  double *x_new, NibbleReport *r)
{
    const SteeringModel *m = model;
    SteeringStep s = {m, {u[STEERING_U_F_rack]}};
    const NibbleOde ode = {N_STATES, step_rhs, step_jacobian, &s};
    memcpy(x_new, x, N_STATES * sizeof(double));
    if (dt <= 0.0)
        return NIBBLE_OK;
    const long count = nibble_substep_count(dt, m->max_substep);
    if (count < 0)
        return nibble_report(r, NIBBLE_STEP_FAILED, "a communication step of %g s is too long", dt);
    const double h = dt / (double)count;
    for (long i = 0; i < count; ++i) {
        const double t_i = t + (double)i * h;
        double start[N_STATES];
        memcpy(start, x_new, sizeof start);
        NibbleStatus status = nibble_trbdf2_advance(&ode, t_i, x_new, h, h, NIBBLE_TRBDF2_TOL, r);
        if (status == NIBBLE_STEP_FAILED) {
            memcpy(x_new, start, sizeof start);
            status = nibble_trbdf2_advance(&ode, t_i, x_new, h, h / 8.0, NIBBLE_TRBDF2_TOL, r);
        }
        if (status != NIBBLE_OK)
            return status;
    }
    return NIBBLE_OK;
}

const NibbleUnitCode steering_code = {
    sizeof(SteeringModel), steering_check_parameters, NULL, steering_initial_state, steering_derivatives,
    steering_outputs_of,   steering_step,             NULL,
};
