/* FMI 2.0 Co-Simulation runtime shared by every native nibble unit.
 *
 * The behaviour follows the Python adapter fmus/common/slave.py, so that a native FMU is a
 * drop-in replacement of its pythonfmu build:
 *   - parameters are checked against their declared limits when initialization ends, in
 *     declaration order, then by the unit (cross-parameter checks, derived constants); a bad
 *     value makes fmi2ExitInitializationMode return fmi2Error with a message naming the variable,
 *     its value and its limit (Python cannot return fmi2Error and refuses the steps instead);
 *   - fmi2DoStep refuses (fmi2Discard, with a message, the state left at the last good
 *     communication point) a step longer than the unit's max_communication_step, one from a time
 *     that is not finite or lies before the time reached, one of more than max_substeps substeps,
 *     a bad input (not finite, outside its range), and a step that would take a state or an output
 *     outside its physical range: no absurd value is ever returned with fmi2OK;
 *   - outputs read before initialization ends are those of the initial state of the values set;
 *   - NULL arrays and pointers are refused with fmi2Error and a message, never dereferenced;
 *   - every message is safe as a printf format ('%' written '%%') and locale independent;
 *   - outputs follow inputs set since the last step (direct feed-through), evaluated lazily when
 *     an output is read;
 *   - the FMU state is (t, x, u, y, parameters): a rollback restores the unit exactly.
 * All instance data lives in the Instance struct: any number of instances per process.
 * The instance and its checks are in nibble_instance.c, the FMU state functions in nibble_fmustate.c.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nibble_instance.h"

/* --- common functions ------------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (nCategories > 0 && !categories)
        return instance_refuse(c, fmi2Error, "fmi2SetDebugLogging: categories is NULL with nCategories = %lu",
                               (unsigned long)nCategories);
    c->logging_on = loggingOn != fmi2False;
    if (nCategories == 0) {
        for (int k = 0; k < N_CATEGORIES; ++k)
            c->category_on[k] = c->logging_on;
        return fmi2OK;
    }
    for (size_t i = 0; i < nCategories; ++i) {
        int found = 0;
        for (int k = 0; k < N_CATEGORIES; ++k) {
            if (categories[i] && strcmp(categories[i], instance_category_names[k]) == 0) {
                c->category_on[k] = c->logging_on;
                found = 1;
            }
        }
        if (!found)
            return instance_refuse(c, fmi2Error, "fmi2SetDebugLogging: unknown log category %s",
                                   categories[i] ? categories[i] : "(null)");
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    const NibbleUnit *unit = &nibble_unit;
    const char *name = instanceName ? instanceName : "";
    Instance probe; /* enough of an instance to log a refusal before one exists */
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)name;
    probe.functions = functions;
    for (int k = 0; k < N_CATEGORIES; ++k)
        probe.category_on[k] = 1;
    if (fmuType != fmi2CoSimulation) {
        instance_log(&probe, fmi2Error, "%s: the %s FMU implements Co-Simulation only", name, unit->model_name);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, unit->guid) != 0) {
        instance_log(&probe, fmi2Error, "%s: GUID %s does not match the FMU's %s", name,
                     fmuGUID ? fmuGUID : "(null)", unit->guid);
        return NULL;
    }
    Instance *c = instance_allocate(unit, name);
    if (!c) {
        instance_log(&probe, fmi2Fatal, "%s: out of memory", name);
        return NULL;
    }
    c->functions = functions;
    c->logging_on = loggingOn != fmi2False;
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    if (component)
        instance_free(component);
}

/* The instance if it is in phase `from` (and then, with `to` >= 0, moves it to `to`); NULL after refusing. */
static Instance *in_phase(fmi2Component component, Phase from, int to, const char *refusal)
{
    Instance *c = component;
    if (c && c->phase != from) {
        instance_refuse(c, fmi2Error, "%s", refusal);
        return NULL;
    }
    if (c && to >= 0)
        c->phase = (Phase)to;
    return c;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    Instance *c = in_phase(component, PHASE_INSTANTIATED, -1,
                           "fmi2SetupExperiment: only allowed after fmi2Instantiate or fmi2Reset");
    if (!c)
        return fmi2Error;
    if (!isfinite(startTime)) {
        NibbleReport r;
        nibble_invalid_value(&r, "startTime", startTime, "a finite number");
        return instance_refuse(c, fmi2Error, "fmi2SetupExperiment: %s", r.text);
    }
    c->header->time = startTime;
    c->initial_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    return in_phase(component, PHASE_INSTANTIATED, PHASE_INITIALIZATION,
                    "fmi2EnterInitializationMode: only allowed after fmi2SetupExperiment")
               ? fmi2OK
               : fmi2Error;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    Instance *c =
        in_phase(component, PHASE_INITIALIZATION, -1, "fmi2ExitInitializationMode: not in initialization mode");
    if (!c)
        return fmi2Error;
    const NibbleUnitCode *code = c->unit->code;
    NibbleReport r;
    c->failed = 0;
    NibbleStatus status = instance_build_model(c, &r);
    if (status == NIBBLE_OK)
        status = instance_check_inputs(c, &r);
    /* Into scratch: a refused initial state (e.g. a start value past its range) must not become
     * the state fmi2GetReal reads in the Error state. */
    if (status == NIBBLE_OK)
        status = code->initial_state(c->model, c->header->time, c->u, c->scratch_x, &r);
    if (status == NIBBLE_OK)
        status = instance_compute_outputs_of(c, c->header->time, c->scratch_x, &r);
    if (status == NIBBLE_OK)
        status = instance_check_ranges(c, c->scratch_x, NULL, c->scratch_y, 0, &r);
    if (status != NIBBLE_OK)
        return instance_fail(c, "initialization failed", r.text);
    memcpy(c->x, c->scratch_x, c->unit->n_states * sizeof(double));
    memcpy(c->y, c->scratch_y, c->unit->n_outputs * sizeof(double));
    c->header->outputs_stale = 0;
    c->phase = PHASE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    return in_phase(component, PHASE_STEP, PHASE_TERMINATED, "fmi2Terminate: only allowed after initialization")
               ? fmi2OK
               : fmi2Error;
}

fmi2Status fmi2Reset(fmi2Component component)
{
    if (!component)
        return fmi2Error;
    instance_set_defaults(component);
    return fmi2OK;
}

/* --- get and set ------------------------------------------------------------------------------------- */

/* One variable of a get (values out) or set (values in) call, as position i of the call's values. */
typedef void (*Access)(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out);

/* Every variable of a get or set call in turn, each of the call's type and, to be set, settable now. */
static fmi2Status access_each(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, NibbleType type,
                              const char *call, Access access, const void *in, void *out)
{
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (nvr > 0 && (!vr || !(in ? in : out)))
        return instance_refuse(c, fmi2Error, "%s: %s is NULL with nvr = %lu", call, vr ? "value" : "vr",
                               (unsigned long)nvr);
    if (in) {
        c->initial_stale = 1;
    } else if (type == NIBBLE_REAL) { /* outputs and states read before initialization ends */
        for (size_t i = 0; i < nvr; ++i) {
            const NibbleVariable *v = vr[i] < c->unit->n_variables ? &c->unit->variables[vr[i]] : NULL;
            if (v && (v->causality == NIBBLE_OUTPUT || v->causality == NIBBLE_STATE)) {
                if (instance_initial_values(c, call) != fmi2OK)
                    return fmi2Error;
                break;
            }
        }
    }
    for (size_t i = 0; i < nvr; ++i) {
        const NibbleVariable *v = instance_find_variable(c, vr[i], type, call);
        if (!v || (in && instance_check_settable(c, v, call) != fmi2OK))
            return fmi2Error;
        access(c, v, i, in, out);
    }
    return fmi2OK;
}

static void get_real(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    fmi2Real *value = out;
    (void)in;
    switch (v->causality) {
    case NIBBLE_PARAMETER: value[i] = c->real[v->slot]; break;
    case NIBBLE_INPUT: value[i] = c->u[v->slot]; break;
    case NIBBLE_OUTPUT:
        instance_refresh_outputs(c);
        value[i] = c->y[v->slot];
        break;
    case NIBBLE_STATE: value[i] = c->x[v->slot]; break;
    }
}

static void set_real(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    const fmi2Real *value = in;
    (void)out;
    if (v->causality == NIBBLE_PARAMETER) {
        c->real[v->slot] = value[i]; /* checked when the model is (re)built */
    } else if (value[i] != c->u[v->slot]) {
        c->u[v->slot] = value[i];
        c->header->outputs_stale = 1;
    }
}

/* Integer and Boolean variables are parameters: one slot each in their array. */
static void get_integer(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    (void)in, ((fmi2Integer *)out)[i] = c->integer[v->slot];
}
static void set_integer(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    (void)out, c->integer[v->slot] = ((const fmi2Integer *)in)[i];
}
static void get_boolean(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    (void)in, ((fmi2Boolean *)out)[i] = c->boolean[v->slot] ? fmi2True : fmi2False;
}
static void set_boolean(Instance *c, const NibbleVariable *v, size_t i, const void *in, void *out)
{
    (void)out, c->boolean[v->slot] = ((const fmi2Boolean *)in)[i] != fmi2False;
}

/* The FMI getters and setters: fmi2GetReal(c, vr, nvr, value) etc. */
#define GETTER(name, type, kind, access)                                                                    \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[])              \
    {                                                                                                       \
        return access_each(c, vr, nvr, kind, #name, access, NULL, value);                                   \
    }
#define SETTER(name, type, kind, access)                                                                    \
    fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const type value[])        \
    {                                                                                                       \
        return access_each(c, vr, nvr, kind, #name, access, value, NULL);                                   \
    }
GETTER(fmi2GetReal, fmi2Real, NIBBLE_REAL, get_real)
SETTER(fmi2SetReal, fmi2Real, NIBBLE_REAL, set_real)
GETTER(fmi2GetInteger, fmi2Integer, NIBBLE_INTEGER, get_integer)
SETTER(fmi2SetInteger, fmi2Integer, NIBBLE_INTEGER, set_integer)
GETTER(fmi2GetBoolean, fmi2Boolean, NIBBLE_BOOLEAN, get_boolean)
SETTER(fmi2SetBoolean, fmi2Boolean, NIBBLE_BOOLEAN, set_boolean)

/* No unit has String variables. */
static fmi2Status no_strings(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const char *call)
{
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (nvr > 0 && !vr)
        return instance_refuse(c, fmi2Error, "%s: vr is NULL with nvr = %lu", call, (unsigned long)nvr);
    if (nvr > 0)
        return instance_refuse(c, fmi2Error, "%s: the %s FMU has no String variables (value reference %u)", call,
                               c->unit->model_name, vr[0]);
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)value;
    return no_strings(component, vr, nvr, "fmi2GetString");
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)value;
    return no_strings(component, vr, nvr, "fmi2SetString");
}

/* --- not provided ----------------------------------------------------------------------------------- */

/* A function the units do not provide: fmi2Error, saying why. */
static fmi2Status not_provided(fmi2Component component, const char *why)
{
    Instance *c = component;
    return c ? instance_refuse(c, fmi2Error, "%s", why) : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return not_provided(component, "fmi2GetDirectionalDerivative: not provided");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return not_provided(component, "fmi2SetRealInputDerivatives: inputs are held over a step (not interpolated)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return not_provided(component, "fmi2GetRealOutputDerivatives: not provided");
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    return not_provided(component, "fmi2CancelStep: steps are never asynchronous");
}

/* --- Co-Simulation -------------------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (c->failed)
        return instance_refuse(c, fmi2Error, "%s", c->failure);
    if (c->phase != PHASE_STEP)
        return instance_refuse(c, fmi2Error, "fmi2DoStep: only allowed after fmi2ExitInitializationMode");
    const NibbleUnit *u = c->unit;
    NibbleReport r;
    NibbleStatus status = NIBBLE_OK;
    if (!instance_model_is_current(c)) /* a tunable parameter changed */
        status = instance_build_model(c, &r);
    if (status == NIBBLE_OK) /* its length and its substeps bounded, its start not in the past */
        status = instance_check_step(c, currentCommunicationPoint, communicationStepSize, &r);
    if (status == NIBBLE_OK)
        status = instance_check_inputs(c, &r);
    if (status == NIBBLE_OK)
        status = u->code->step(c->model, currentCommunicationPoint, c->x, c->u, communicationStepSize,
                               c->scratch_x, &r);
    if (status == NIBBLE_OK) {
        for (size_t i = 0; i < u->n_states; ++i) {
            if (!isfinite(c->scratch_x[i])) {
                status = nibble_report(&r, NIBBLE_STEP_FAILED,
                                       "state %s became non-finite; try a smaller communication step",
                                       u->states[i].name);
                break;
            }
        }
    }
    /* nothing is kept unless the new state and its outputs are within their physical ranges */
    const double end = currentCommunicationPoint + communicationStepSize;
    if (status == NIBBLE_OK)
        status = instance_check_ranges(c, c->scratch_x, NULL, NULL, 1, &r);
    if (status == NIBBLE_OK)
        status = instance_compute_outputs_of(c, end, c->scratch_x, &r);
    if (status == NIBBLE_OK)
        status = instance_check_ranges(c, NULL, NULL, c->scratch_y, 1, &r);
    if (status != NIBBLE_OK)
        return instance_refuse(c, fmi2Discard, "%s at t = %.6g s: %s", c->name, currentCommunicationPoint, r.text);
    memcpy(c->x, c->scratch_x, u->n_states * sizeof(double));
    memcpy(c->y, c->scratch_y, u->n_outputs * sizeof(double));
    c->header->time = end;
    c->header->outputs_stale = 0;
    return fmi2OK;
}

/* fmi2Get*Status: the one status kind each provides (fmi2GetIntegerStatus none); fmi2Discard otherwise. */
#define STATUS_GETTER(name, type, kind, value_of)                                                           \
    fmi2Status name(fmi2Component component, const fmi2StatusKind s, type *value)                           \
    {                                                                                                       \
        Instance *c = component;                                                                            \
        if (!c || !value)                                                                                   \
            return fmi2Error;                                                                               \
        if ((int)s != (int)(kind))                                                                          \
            return instance_refuse(c, fmi2Discard, "%s: status kind %d not provided", #name, (int)s);       \
        *value = (value_of);                                                                                \
        return fmi2OK;                                                                                      \
    }
STATUS_GETTER(fmi2GetStatus, fmi2Status, fmi2DoStepStatus, fmi2OK) /* no asynchronous step is ever pending */
STATUS_GETTER(fmi2GetRealStatus, fmi2Real, fmi2LastSuccessfulTime, c->header->time)
STATUS_GETTER(fmi2GetIntegerStatus, fmi2Integer, -1, 0) /* FMI 2.0 defines no Integer status */
STATUS_GETTER(fmi2GetBooleanStatus, fmi2Boolean, fmi2Terminated, fmi2False) /* the unit never ends a run itself */
STATUS_GETTER(fmi2GetStringStatus, fmi2String, fmi2PendingStatus, "")
