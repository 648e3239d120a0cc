/* The contract between the FMI 2.0 Co-Simulation runtime (nibble_fmi2.c) and one unit's C code.
 *
 * A unit is, as in fmus/common/unit.py, a pure function of an explicit state vector x: its
 * "model" struct holds only constants derived from validated parameters (plus scratch that is a
 * pure function of them, such as a cached Newton matrix), never a hidden integrator state. That
 * keeps fmi2GetFMUstate/fmi2SetFMUstate a copy of (t, x, u, y, parameters).
 *
 * Two halves make a unit:
 *   - a table generated from the unit's Python declarations (PARAMETERS, INPUTS, OUTPUTS, STATES;
 *     fmus/common/c_variables.py) naming every variable, its value reference, limits and start;
 *   - hand-written glue plus sympy-generated equations that fill in NibbleUnitCode.
 */
#ifndef NIBBLE_UNIT_H
#define NIBBLE_UNIT_H

#include "nibble_symbols.h"

#include <stddef.h>

/* Largest dense linear system any unit solves (the suspension's 14x14 Newton matrix). */
#define NIBBLE_MAX_DIM 32
/* Size of a refusal message (the variable, its value and its limit). */
#define NIBBLE_MESSAGE_SIZE 512

typedef enum {
    NIBBLE_OK = 0,
    NIBBLE_INVALID = 1,     /* a parameter or input outside its limits: the call is refused */
    NIBBLE_STEP_FAILED = 2  /* the integrator could not advance (Newton failure, non-finite state) */
} NibbleStatus;

/* Why a unit function refused; filled by nibble_report / nibble_invalid_value. */
typedef struct {
    char text[NIBBLE_MESSAGE_SIZE];
} NibbleReport;

/* printf-style message into r; returns status (so `return nibble_report(r, ...)` reads well). */
NibbleStatus nibble_report(NibbleReport *r, NibbleStatus status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* "<name> = <value> is invalid: it must be <limit>", the message of fmus.common.errors.InvalidValueError
 * (value written as Python's repr of a float). Returns NIBBLE_INVALID. */
NibbleStatus nibble_invalid_value(NibbleReport *r, const char *name, double value, const char *limit_format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Python's repr() of a float (shortest round-trip digits), for messages. */
void nibble_float_repr(double value, char *buffer, size_t size);

/* vsnprintf/snprintf with the "C" numeric conventions whatever the host's LC_NUMERIC (a host in
 * a German locale would otherwise print 150.5 as "150,5"): every message goes through these. */
int nibble_vformat(char *buffer, size_t size, const char *format, va_list args);
int nibble_format(char *buffer, size_t size, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* --- the variable table (generated) ------------------------------------------------------------ */

typedef enum { NIBBLE_PARAMETER, NIBBLE_INPUT, NIBBLE_OUTPUT, NIBBLE_STATE } NibbleCausality;
typedef enum { NIBBLE_REAL, NIBBLE_INTEGER, NIBBLE_BOOLEAN } NibbleType;

/* One FMI variable; the table is indexed by value reference (0, 1, ... as pythonfmu numbers them). */
typedef struct {
    const char *name;
    NibbleCausality causality;
    NibbleType type;
    int slot;    /* index into the parameter array of its type, or into u, y or x */
    int tunable; /* parameters only: may change in step mode */
} NibbleVariable;

/* Declared limits of a parameter or an input (fmus.common.variables; an input's minimum is
 * never exclusive). */
typedef struct {
    int has_minimum;
    double minimum;
    int exclusive_minimum;
    int has_maximum;
    double maximum;
} NibbleLimits;

/* An input, output or state; its declared limits (fmus.common.variables.Signal, inclusive) are
 * its physical range: the runtime refuses an input outside them, and a step (or an initialization)
 * that would take an output or a state outside them. */
typedef struct {
    const char *name;
    const char *unit; /* as a limit shows it after its number: " m/s", "" when dimensionless */
    double start;
    NibbleLimits limits;
} NibbleSignal;

/* A parameter (fmus.common.variables.Param): its name, unit, start value and limits as a signal
 * has them, and for an Integer enumeration its choices. Boolean ones only use name and start. */
typedef struct {
    NibbleSignal declared;
    int n_choices;
    const int *choices;
} NibbleParameterSpec;

/* Current parameter values, by type, in declaration order. */
typedef struct {
    const double *real;
    const int *integer;
    const int *boolean; /* 0 or 1 */
} NibbleParameters;

/* --- the unit's code (hand-written glue around generated equations) --------------------------- */

typedef struct {
    /* bytes of the unit's model struct (derived constants and scratch), zeroed before setup */
    size_t model_size;
    /* Cross-parameter checks and derived constants, after each parameter passed its own limits
     * (UnitModel.__init__ / check_parameters). */
    NibbleStatus (*check_parameters)(void *model, const NibbleParameters *p, NibbleReport *r);
    /* NIBBLE_INVALID naming the first bad input beyond the declared limits, which the runtime already
     * checked (NaN/inf, min/max); NULL when there is nothing more to check. */
    NibbleStatus (*check_inputs)(const void *model, const double *u, NibbleReport *r);
    NibbleStatus (*initial_state)(void *model, double t0, const double *u, double *x, NibbleReport *r);
    /* dx/dt with the inputs as given at t (UnitModel.derivatives). */
    NibbleStatus (*derivatives)(void *model, double t, const double *x, const double *u, double *dxdt,
                                NibbleReport *r);
    /* every output, in OUTPUTS order */
    NibbleStatus (*outputs)(void *model, double t, const double *x, const double *u, double *y,
                            NibbleReport *r);
    /* the state at t + dt with u held over the step; x_new may not alias x */
    NibbleStatus (*step)(void *model, double t, const double *x, const double *u, double dt, double *x_new,
                         NibbleReport *r);
    /* the state to evaluate outputs with when new inputs are set at the current time; NULL: unchanged */
    void (*resample)(const void *model, double *x);
} NibbleUnitCode;

/* Everything the runtime needs about one unit: the generated table plus the code. */
typedef struct {
    const char *model_name;
    const char *guid;
    /* the tables (NULL when empty) and their lengths */
    const NibbleVariable *variables; /* indexed by value reference */
    const NibbleParameterSpec *real_parameters, *integer_parameters, *boolean_parameters;
    const NibbleSignal *inputs, *outputs, *states;
    size_t n_variables, n_real, n_integer, n_boolean, n_inputs, n_outputs, n_states;
    const NibbleUnitCode *code;
    /* the work one fmi2DoStep may do (fmus/common/contract.md, "Work per step"): its longest
     * communication step, its most substeps, and the slot of the Real parameter max_substep that
     * sets the substeps (-1: the unit has none, its step is exact) */
    double max_communication_step;
    long max_substeps;
    int max_substep_parameter;
} NibbleUnit;

/* Defined by the generated table of the unit this FMU is built from. */
extern const NibbleUnit nibble_unit;

#endif /* NIBBLE_UNIT_H */
