/* Native Tire, the fixed-hub transfer (see tire_unit.c): TireModel.linear_system and
 * uniformity_transfer, in the same floating-point order. */
#include <string.h>

#include "nibble_linalg.h"
#include "tire_model.h"

/* Constants of the uniform tire (no nonuniformity): TireModel._uniform_par. */
static void uniform_par(const double *par, double *uniform)
{
    memcpy(uniform, par, TIRE_EQ_PAR_COUNT * sizeof(double));
    uniform[TIRE_EQ_PAR_m] = 0.0;
    uniform[TIRE_EQ_PAR_mw] = 0.0;
    uniform[TIRE_EQ_PAR_A_RO] = 0.0;
    uniform[TIRE_EQ_PAR_eps_kz] = 0.0;
    uniform[TIRE_EQ_PAR_Sx] = 0.0;
    uniform[TIRE_EQ_PAR_Sz] = 0.0;
    uniform[TIRE_EQ_PAR_phase_Sx] = 0.0;
    uniform[TIRE_EQ_PAR_phase_Sz] = 0.0;
}

/* b = rhs with a unit footprint source (parameter source_index) - rhs of the uniform tire f0, at x0 */
static void source_column(const TireConstants *uniform, int source_index, const double *x0, const double *hub,
                          const double *f0, double *b)
{
    TireConstants source;
    double f_s[N_EQ];
    memcpy(source.par, uniform->par, sizeof source.par);
    source.par[source_index] = 1.0;
    prepare_constants(&source);
    rhs(&source, x0, hub, f_s);
    for (int i = 0; i < N_EQ; ++i)
        b[i] = f_s[i] - f0[i];
}

/* Complex fixed-hub transfer from the footprint sources (unit Sx, Sz) to Fx_hub, Fz_hub at the
 * wheel-order frequency omega: c (i omega I - A)^-1 b of TireModel.linear_system. */
NibbleStatus tire_uniformity_transfer(const double *par, double omega, NibbleComplex *h_x, NibbleComplex *h_z,
                                      NibbleReport *r)
{
    TireConstants uniform; /* the uniform tire */
    double x0[N_EQ] = {0.0}, hub[TIRE_EQ_HUB_COUNT] = {0.0};
    double entries[TIRE_EQ_JACOBIAN_COUNT], f0[N_EQ], b_x[N_EQ], b_z[N_EQ];
    double out0[TIRE_EQ_OUT_COUNT], out_j[TIRE_EQ_OUT_COUNT], c_x[N_EQ], c_z[N_EQ];
    hub[TIRE_EQ_HUB_Omega0] = omega;
    uniform_par(par, uniform.par);
    prepare_constants(&uniform);
    double a[N_EQ * N_EQ] = {0.0};
    jacobian_entries(&uniform, x0, hub, entries);
    for (int k = 0; k < TIRE_EQ_JACOBIAN_COUNT; ++k)
        a[tire_jacobian_rows[k] * N_EQ + tire_jacobian_cols[k]] = entries[k];
    rhs(&uniform, x0, hub, f0);
    source_column(&uniform, TIRE_EQ_PAR_Sx, x0, hub, f0, b_x);
    source_column(&uniform, TIRE_EQ_PAR_Sz, x0, hub, f0, b_z);
    hub_outputs(&uniform, x0, hub, 0.0, out0);
    for (int j = 0; j < N_EQ; ++j) { /* the sidewall forces are linear in x (mw = 0) */
        double xj[N_EQ] = {0.0};
        xj[j] = 1.0;
        hub_outputs(&uniform, xj, hub, 0.0, out_j);
        c_x[j] = out_j[TIRE_EQ_OUT_Fx_sidewall] - out0[TIRE_EQ_OUT_Fx_sidewall];
        c_z[j] = out_j[TIRE_EQ_OUT_Fz_sidewall] - out0[TIRE_EQ_OUT_Fz_sidewall];
    }
    /* resolvent = inv(i omega I - A), as np.linalg.inv: solve for the identity */
    NibbleComplex m[N_EQ * N_EQ], resolvent[N_EQ * N_EQ];
    for (int i = 0; i < N_EQ; ++i)
        for (int j = 0; j < N_EQ; ++j) {
            m[i * N_EQ + j].re = 0.0 - a[i * N_EQ + j];
            m[i * N_EQ + j].im = i == j ? omega : 0.0;
            resolvent[i * N_EQ + j].re = i == j ? 1.0 : 0.0;
            resolvent[i * N_EQ + j].im = 0.0;
        }
    if (nibble_complex_solve_many(N_EQ, m, resolvent, N_EQ) != 0)
        return nibble_report(r, NIBBLE_INVALID, "uniformity_speed: the fixed-hub tire has a singular "
                                                "transfer at %.6g rad/s", omega);
    /* (c @ resolvent), then @ b, as numpy evaluates it; a real times a complex scales both parts */
    NibbleComplex row_x[N_EQ], row_z[N_EQ];
    for (int j = 0; j < N_EQ; ++j) {
        NibbleComplex sx = {0.0, 0.0}, sz = {0.0, 0.0};
        for (int i = 0; i < N_EQ; ++i) {
            const NibbleComplex rij = resolvent[i * N_EQ + j];
            sx.re += c_x[i] * rij.re, sx.im += c_x[i] * rij.im;
            sz.re += c_z[i] * rij.re, sz.im += c_z[i] * rij.im;
        }
        row_x[j] = sx;
        row_z[j] = sz;
    }
    NibbleComplex sx = {0.0, 0.0}, sz = {0.0, 0.0};
    for (int j = 0; j < N_EQ; ++j) {
        sx.re += row_x[j].re * b_x[j], sx.im += row_x[j].im * b_x[j];
        sz.re += row_z[j].re * b_z[j], sz.im += row_z[j].im * b_z[j];
    }
    *h_x = sx;
    *h_z = sz;
    return NIBBLE_OK;
}

