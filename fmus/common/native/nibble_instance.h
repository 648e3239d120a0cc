/* The instance data of the FMI 2.0 runtime (nibble_fmi2.c, nibble_fmustate.c) and the helpers
 * that work on it (nibble_instance.c): internal to the runtime, not part of the unit interface. */
#ifndef NIBBLE_INSTANCE_H
#define NIBBLE_INSTANCE_H

#include "nibble_symbols.h"

#include "fmi2Functions.h"
#include "nibble_unit.h"

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP, PHASE_TERMINATED, PHASE_ERROR } Phase;

/* Log categories of the modelDescription (the pythonfmu ones), indexed by fmi2Status. */
enum { CATEGORY_ALL, CATEGORY_WARNING, CATEGORY_DISCARD, CATEGORY_ERROR, CATEGORY_FATAL, N_CATEGORIES };
extern const char *const instance_category_names[N_CATEGORIES];

/* The data a rollback restores, in one block so that an FMU state is one copy. */
typedef struct {
    double time;
    int outputs_stale; /* inputs changed since the outputs were computed */
} DynamicHeader;

typedef struct {
    const NibbleUnit *unit;
    char *name;
    /* The host's callbacks, read at each use: FMI 2.0 has the environment keep the struct valid
     * until fmi2FreeInstance, and hosts (FMPy users) replace the logger in it after instantiation. */
    const fmi2CallbackFunctions *functions;
    int logging_on;
    int category_on[N_CATEGORIES];
    Phase phase;
    /* dynamic block: header, x, u, y, real parameters, integer parameters, boolean parameters */
    unsigned char *block;
    size_t block_size;
    DynamicHeader *header;
    double *x, *u, *y, *real;
    int *integer, *boolean;
    /* the unit's model struct, a spare one to build into, and the parameters it was built from */
    void *model, *spare_model;
    int model_ready;
    unsigned char *model_parameters; /* copy of the parameter part of the block */
    size_t parameters_offset, parameters_size;
    double *scratch_y; /* outputs being computed (kept only if the unit succeeds) */
    double *scratch_x;
    int initial_stale; /* set since the values read in Initialization Mode were computed */
    int failed; /* initialization failed: every step is refused with this message */
    char failure[NIBBLE_MESSAGE_SIZE + 256];
} Instance;

#if defined(__GNUC__)
#define NIBBLE_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define NIBBLE_PRINTF(f, a)
#endif

/* Log a message with status (debug messages, status fmi2OK, only with logging on). */
void instance_log(const Instance *c, fmi2Status status, const char *format, ...) NIBBLE_PRINTF(3, 4);
/* Refuse a call: log the message with status and return status. */
fmi2Status instance_refuse(Instance *c, fmi2Status status, const char *format, ...) NIBBLE_PRINTF(3, 4);
/* Initialization (or a rollback) failed: remember why, log it, enter the error state. */
fmi2Status instance_fail(Instance *c, const char *what, const char *why);

/* A new instance of unit with its start values; NULL when out of memory. */
Instance *instance_allocate(const NibbleUnit *unit, const char *name);
void instance_free(Instance *c);
/* The start values of every variable, phase instantiated (fmi2Reset). */
void instance_set_defaults(Instance *c);

/* Build the unit's model from the current parameters (each against its declaration first). */
NibbleStatus instance_build_model(Instance *c, NibbleReport *r);
/* Whether the model was built from the parameters the instance has now. */
int instance_model_is_current(const Instance *c);
NibbleStatus instance_check_inputs(const Instance *c, NibbleReport *r);
/* The unit's outputs into scratch_y, every one computed and finite. */
NibbleStatus instance_compute_outputs(Instance *c, NibbleReport *r);
/* Outputs follow inputs set since the last step (slave.UnitSlave._output). */
void instance_refresh_outputs(Instance *c);

/* The unit's outputs at (t, x) into scratch_y, every one computed and finite. */
NibbleStatus instance_compute_outputs_of(Instance *c, double t, const double *x, NibbleReport *r);
/* States x, inputs u and outputs y (any of them NULL) within their physical ranges, in that order;
 * in_step words the refusal as a step that would leave them. */
NibbleStatus instance_check_ranges(const Instance *c, const double *x, const double *u, const double *y,
                                   int in_step, NibbleReport *r);
/* A step of size h from t the instance may take: h within (0, max_communication_step], t finite and
 * not before the time reached, at most max_substeps substeps of max_substep. */
NibbleStatus instance_check_step(const Instance *c, double t, double h, NibbleReport *r);
/* Before initialization ends: the initial state and outputs from the values set so far (computed
 * again only after a set), so that a read returns what initialization will give; the refusal
 * (fmi2Error) when those values give none. */
fmi2Status instance_initial_values(Instance *c, const char *call);

/* The variable of value reference vr if it has the type the call takes; NULL after refusing. */
const NibbleVariable *instance_find_variable(Instance *c, fmi2ValueReference vr, NibbleType type, const char *call);
/* fmi2OK if the call may set v now, else the refusal. */
fmi2Status instance_check_settable(Instance *c, const NibbleVariable *v, const char *call);

#endif
