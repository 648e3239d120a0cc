/* The native Tire's model struct and what its two files share: tire_unit.c (the glue of
 * TireModel) and tire_uniformity.c (the fixed-hub transfer that sizes the force-variation sources).
 * See tire_unit.c for what they do. */
#ifndef TIRE_MODEL_H
#define TIRE_MODEL_H

#include "nibble_linalg.h"
#include "nibble_unit.h"
#include "tire_equations.h"
#include "tire_variables.h"

#define N_EQ TIRE_EQ_X_COUNT /* 15 states of the equations; x has hub_input_age in addition */
#define N_IMPLICIT (N_EQ - 1) /* the spin angle is advanced exactly, not by the integrator */

/* x is the equations' state vector followed by hub_input_age (TireModel.STATES) */
typedef char tire_states_match_the_derivation[((int)TIRE_X_turn_slip_lagged == (int)TIRE_EQ_X_turn_slip_lagged &&
                                               (int)TIRE_X_hub_input_age == (int)N_EQ && (int)TIRE_X_COUNT == (int)N_EQ + 1)
                                                  ? 1 : -1];

/* TireModel.NEWTON_TOL: Newton tolerance of the implicit stages (relative to 1 + |state|) */
#define NEWTON_TOL 1e-8

/* The model constants of the generated equations (TireModel._par) and the common subexpressions
 * of them alone, which the generated functions take precomputed (codegen_c.CFunction.constant). */
typedef struct {
    double par[TIRE_EQ_PAR_COUNT];
    double rhs[TIRE_RHS_CONSTANT_COUNT];
    double jacobian[TIRE_JACOBIAN_ENTRIES_CONSTANT_COUNT];
    double outputs[TIRE_HUB_OUTPUTS_CONSTANT_COUNT];
} TireConstants;

typedef struct {
    TireConstants eq;
    double R, kz, kT, max_substep;
    int hub_held; /* hub_held_over_step: the thesis's three-step scheme */
    int hub_at_end; /* hub_inputs_at_step_end: the hub path runs backward from the held inputs */
} TireModel;

/* --- the generated equations with their precomputed constants --------------------------------------- */

static inline void prepare_constants(TireConstants *k)
{
    tire_rhs_constants(k->par, k->rhs);
    tire_jacobian_entries_constants(k->par, k->jacobian);
    tire_hub_outputs_constants(k->par, k->outputs);
}

static inline void rhs(const TireConstants *k, const double *x, const double *hub, double *dxdt)
{
    tire_rhs(x, hub, k->par, k->rhs, dxdt);
}

static inline void jacobian_entries(const TireConstants *k, const double *x, const double *hub, double *entries)
{
    tire_jacobian_entries(x, hub, k->par, k->jacobian, entries);
}

static inline void hub_outputs(const TireConstants *k, const double *x, const double *hub, double phi_H_acc, double *out)
{
    tire_hub_outputs(x, hub, k->par, phi_H_acc, k->outputs, out);
}

/* Complex fixed-hub transfer from the footprint sources (unit Sx, Sz) to Fx_hub, Fz_hub at the
 * wheel-order frequency omega (TireModel.uniformity_transfer), for the model constants par. */
NibbleStatus tire_uniformity_transfer(const double *par, double omega, NibbleComplex *h_x, NibbleComplex *h_z,
                                      NibbleReport *r);

#endif /* TIRE_MODEL_H */
