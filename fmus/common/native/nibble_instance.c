/* The instance of the FMI 2.0 runtime: its data, logging, the parameter, input and output checks
 * of fmus/common/slave.py and fmus/common/variables.py, variable lookup. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nibble_instance.h"

const char *const instance_category_names[N_CATEGORIES] = {
    "logAll", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
};

/* --- logging ------------------------------------------------------------------------------------ */

void instance_log(const Instance *c, fmi2Status status, const char *format, ...)
{
    int category = CATEGORY_ALL;
    switch (status) {
    case fmi2Warning: category = CATEGORY_WARNING; break;
    case fmi2Discard: category = CATEGORY_DISCARD; break;
    case fmi2Error: category = CATEGORY_ERROR; break;
    case fmi2Fatal: category = CATEGORY_FATAL; break;
    default: break;
    }
    if (!c->functions || !c->functions->logger || !c->category_on[category])
        return;
    if (category == CATEGORY_ALL && !c->logging_on)
        return; /* debug messages only with logging on; status messages always, unless disabled */
    char message[NIBBLE_MESSAGE_SIZE + 512];
    va_list args;
    va_start(args, format);
    nibble_vformat(message, sizeof message, format, args);
    va_end(args);
    /* FMI 2.0 (sec. 2.1.5) makes the message the logger's printf format, and hosts format it (FMPy's
     * C proxy does). It holds strings the host chose (instance name, GUID, category names): each
     * '%' is written '%%', which prints as '%', so no host reads arguments that were never passed. */
    char escaped[2 * sizeof message];
    size_t k = 0;
    for (const char *p = message; *p; ++p) {
        if (*p == '%')
            escaped[k++] = '%';
        escaped[k++] = *p;
    }
    escaped[k] = '\0';
    c->functions->logger(c->functions->componentEnvironment, c->name, status, instance_category_names[category],
                         escaped);
}

fmi2Status instance_refuse(Instance *c, fmi2Status status, const char *format, ...)
{
    char message[NIBBLE_MESSAGE_SIZE + 512];
    va_list args;
    va_start(args, format);
    nibble_vformat(message, sizeof message, format, args);
    va_end(args);
    instance_log(c, status, "%s", message);
    return status;
}

fmi2Status instance_fail(Instance *c, const char *what, const char *why)
{
    nibble_format(c->failure, sizeof c->failure, "%s: %s: %s", c->name, what, why);
    c->failed = 1;
    c->phase = PHASE_ERROR;
    instance_log(c, fmi2Error, "%s", c->failure);
    return fmi2Error;
}

/* --- instance data -------------------------------------------------------------------------------- */

static size_t align8(size_t n)
{
    return (n + 7u) & ~(size_t)7u;
}

/* The offset of the next count elements of size bytes in the dynamic block; advances offset. */
static size_t carve(size_t *offset, size_t count, size_t size)
{
    const size_t at = *offset;
    *offset += count * size;
    return at;
}

void instance_set_defaults(Instance *c)
{
    const NibbleUnit *u = c->unit;
    memset(c->block, 0, c->block_size);
    for (size_t i = 0; i < u->n_inputs; ++i)
        c->u[i] = u->inputs[i].start;
    for (size_t i = 0; i < u->n_outputs; ++i)
        c->y[i] = u->outputs[i].start;
    for (size_t i = 0; i < u->n_real; ++i)
        c->real[i] = u->real_parameters[i].declared.start;
    for (size_t i = 0; i < u->n_integer; ++i)
        c->integer[i] = (int)u->integer_parameters[i].declared.start;
    for (size_t i = 0; i < u->n_boolean; ++i)
        c->boolean[i] = u->boolean_parameters[i].declared.start != 0.0;
    c->model_ready = 0;
    c->initial_stale = 1;
    c->failed = 0;
    c->failure[0] = '\0';
    c->phase = PHASE_INSTANTIATED;
}

Instance *instance_allocate(const NibbleUnit *unit, const char *name)
{
    Instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->unit = unit;
    size_t offset = align8(sizeof(DynamicHeader));
    const size_t x_offset = carve(&offset, unit->n_states, sizeof(double));
    const size_t u_offset = carve(&offset, unit->n_inputs, sizeof(double));
    const size_t y_offset = carve(&offset, unit->n_outputs, sizeof(double));
    const size_t real_offset = carve(&offset, unit->n_real, sizeof(double));
    const size_t integer_offset = carve(&offset, unit->n_integer, sizeof(int));
    const size_t boolean_offset = carve(&offset, unit->n_boolean, sizeof(int));
    c->block_size = align8(offset);
    c->parameters_offset = real_offset;
    c->parameters_size = offset - real_offset;
    const size_t model_size = align8(unit->code->model_size ? unit->code->model_size : 1);
    c->block = calloc(1, c->block_size);
    c->model = calloc(1, model_size);
    c->spare_model = calloc(1, model_size);
    c->model_parameters = calloc(1, c->parameters_size + 1);
    c->scratch_y = calloc(unit->n_outputs + 1, sizeof(double));
    c->scratch_x = calloc(unit->n_states + 1, sizeof(double));
    c->name = malloc(strlen(name) + 1);
    if (!c->block || !c->model || !c->spare_model || !c->model_parameters || !c->scratch_y || !c->scratch_x ||
        !c->name) {
        instance_free(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->header = (DynamicHeader *)c->block;
    c->x = (double *)(c->block + x_offset);
    c->u = (double *)(c->block + u_offset);
    c->y = (double *)(c->block + y_offset);
    c->real = (double *)(c->block + real_offset);
    c->integer = (int *)(c->block + integer_offset);
    c->boolean = (int *)(c->block + boolean_offset);
    for (int k = 0; k < N_CATEGORIES; ++k)
        c->category_on[k] = 1;
    instance_set_defaults(c);
    return c;
}

void instance_free(Instance *c)
{
    free(c->block);
    free(c->model);
    free(c->spare_model);
    free(c->model_parameters);
    free(c->scratch_y);
    free(c->scratch_x);
    free(c->name);
    free(c);
}

static NibbleParameters current_parameters(const Instance *c)
{
    NibbleParameters p = {c->real, c->integer, c->boolean};
    return p;
}

/* --- parameter and input checks (fmus.common.variables) ------------------------------------------ */

/* Refuse a value of the variable `name` outside its declared limits, naming the limit. */
static NibbleStatus check_limits(const char *name, const char *unit, const NibbleLimits *l, double value,
                                 NibbleReport *r)
{
    if (l->has_minimum) {
        if (l->exclusive_minimum && !(value > l->minimum))
            return nibble_invalid_value(r, name, value, "> %g%s", l->minimum, unit);
        if (!l->exclusive_minimum && !(value >= l->minimum))
            return nibble_invalid_value(r, name, value, ">= %g%s", l->minimum, unit);
    }
    if (l->has_maximum && !(value <= l->maximum))
        return nibble_invalid_value(r, name, value, "<= %g%s", l->maximum, unit);
    return NIBBLE_OK;
}

static NibbleStatus check_integer(const NibbleParameterSpec *spec, int value, NibbleReport *r)
{
    if (spec->n_choices > 0) {
        int admissible = 0;
        char list[256] = "[";
        size_t used = 1;
        for (int k = 0; k < spec->n_choices; ++k) {
            admissible |= spec->choices[k] == value;
            used += (size_t)snprintf(list + used, sizeof list - used, k ? ", %d" : "%d", spec->choices[k]);
            if (used >= sizeof list)
                used = sizeof list - 1;
        }
        snprintf(list + used, sizeof list - used, "]");
        if (!admissible)
            return nibble_report(r, NIBBLE_INVALID, "%s = %d is invalid: it must be one of %s",
                                 spec->declared.name, value, list);
    }
    const NibbleSignal *d = &spec->declared;
    if (d->limits.has_minimum || d->limits.has_maximum) {
        /* same limits as a Real, but the value is shown as an integer */
        NibbleReport limit;
        if (check_limits(d->name, d->unit, &d->limits, (double)value, &limit) != NIBBLE_OK) {
            const char *must = strstr(limit.text, "it must be ");
            return nibble_report(r, NIBBLE_INVALID, "%s = %d is invalid: %s", d->name, value,
                                 must ? must : limit.text);
        }
    }
    return NIBBLE_OK;
}

/* Each parameter against its own declaration, in declaration (value reference) order. */
static NibbleStatus check_declared_parameters(const Instance *c, NibbleReport *r)
{
    const NibbleUnit *u = c->unit;
    for (size_t vr = 0; vr < u->n_variables; ++vr) {
        const NibbleVariable *v = &u->variables[vr];
        if (v->causality != NIBBLE_PARAMETER)
            continue;
        NibbleStatus status = NIBBLE_OK;
        if (v->type == NIBBLE_REAL) {
            const NibbleSignal *spec = &u->real_parameters[v->slot].declared;
            double value = c->real[v->slot];
            if (!isfinite(value))
                status = nibble_invalid_value(r, spec->name, value, "a finite number");
            else
                status = check_limits(spec->name, spec->unit, &spec->limits, value, r);
        } else if (v->type == NIBBLE_INTEGER) {
            status = check_integer(&u->integer_parameters[v->slot], c->integer[v->slot], r);
        }
        if (status != NIBBLE_OK)
            return status;
    }
    return NIBBLE_OK;
}

/* Build the unit's model from the current parameters into the spare struct; swap it in on success. */
NibbleStatus instance_build_model(Instance *c, NibbleReport *r)
{
    NibbleStatus status = check_declared_parameters(c, r);
    if (status != NIBBLE_OK)
        return status;
    const NibbleUnitCode *code = c->unit->code;
    memset(c->spare_model, 0, code->model_size);
    NibbleParameters p = current_parameters(c);
    status = code->check_parameters(c->spare_model, &p, r);
    if (status != NIBBLE_OK)
        return status;
    void *built = c->spare_model;
    c->spare_model = c->model;
    c->model = built;
    c->model_ready = 1;
    memcpy(c->model_parameters, c->block + c->parameters_offset, c->parameters_size);
    return NIBBLE_OK;
}

int instance_model_is_current(const Instance *c)
{
    return c->model_ready && memcmp(c->model_parameters, c->block + c->parameters_offset, c->parameters_size) == 0;
}

NibbleStatus instance_check_inputs(const Instance *c, NibbleReport *r)
{
    const NibbleUnit *u = c->unit;
    for (size_t i = 0; i < u->n_inputs; ++i) { /* fmus.common.variables.check_finite_inputs */
        const NibbleSignal *s = &u->inputs[i];
        if (!isfinite(c->u[i]))
            return nibble_invalid_value(r, s->name, c->u[i], "a finite number");
        NibbleStatus status = check_limits(s->name, s->unit, &s->limits, c->u[i], r);
        if (status != NIBBLE_OK)
            return status;
    }
    return u->code->check_inputs ? u->code->check_inputs(c->model, c->u, r) : NIBBLE_OK;
}

/* The unit's outputs into scratch_y. Every slot must be written with a finite value: a glue that
 * misses an output (say, a new one declared in Python) is reported, not left at a stale value. */
NibbleStatus instance_compute_outputs(Instance *c, NibbleReport *r)
{
    return instance_compute_outputs_of(c, c->header->time, c->x, r);
}

NibbleStatus instance_compute_outputs_of(Instance *c, double t, const double *x, NibbleReport *r)
{
    const NibbleUnit *u = c->unit;
    for (size_t i = 0; i < u->n_outputs; ++i)
        c->scratch_y[i] = NAN;
    NibbleStatus status = u->code->outputs(c->model, t, x, c->u, c->scratch_y, r);
    for (size_t i = 0; status == NIBBLE_OK && i < u->n_outputs; ++i)
        if (!isfinite(c->scratch_y[i]))
            status = nibble_report(r, NIBBLE_STEP_FAILED, "output %s is not finite (or not computed)",
                                   u->outputs[i].name);
    return status;
}

void instance_refresh_outputs(Instance *c)
{
    if (c->header->outputs_stale && c->model_ready && !c->failed) {
        const NibbleUnitCode *code = c->unit->code;
        NibbleReport r;
        NibbleStatus status = instance_check_inputs(c, &r); /* a bad input keeps the last good outputs */
        if (status == NIBBLE_OK) {
            if (code->resample)
                code->resample(c->model, c->x);
            status = instance_compute_outputs(c, &r);
        }
        if (status == NIBBLE_OK) /* outputs beyond their range are not taken either */
            status = instance_check_ranges(c, NULL, NULL, c->scratch_y, 0, &r);
        if (status == NIBBLE_OK)
            memcpy(c->y, c->scratch_y, c->unit->n_outputs * sizeof(double));
        else
            instance_log(c, fmi2Warning, "%s: outputs not updated: %s", c->name, r.text);
    }
    c->header->outputs_stale = 0;
}

/* --- physical ranges and the work of one step (fmus.common.variables, slave.UnitSlave._step) --------- */

static int outside(const NibbleLimits *l, double value)
{
    return (l->has_minimum && !(value >= l->minimum)) || (l->has_maximum && !(value <= l->maximum));
}

/* "[lo, hi] unit", ">= lo unit" or "<= hi unit" (variables.range_text) */
static void range_text(const NibbleSignal *s, char *buffer, size_t size)
{
    const NibbleLimits *l = &s->limits;
    if (l->has_minimum && l->has_maximum)
        nibble_format(buffer, size, "[%g, %g]%s", l->minimum, l->maximum, s->unit);
    else if (l->has_minimum)
        nibble_format(buffer, size, ">= %g%s", l->minimum, s->unit);
    else
        nibble_format(buffer, size, "<= %g%s", l->maximum, s->unit);
}

static NibbleStatus range_exit(const NibbleSignal *s, double value, int in_step, NibbleReport *r)
{
    char shown[40], range[128];
    nibble_float_repr(value, shown, sizeof shown);
    range_text(s, range, sizeof range);
    if (in_step)
        return nibble_report(r, NIBBLE_STEP_FAILED,
                             "the step would take %.128s to %s, outside its physical range %s; the state stays at"
                             " the start of the step",
                             s->name, shown, range);
    return nibble_report(r, NIBBLE_STEP_FAILED, "%.128s = %s is outside its physical range %s", s->name, shown, range);
}

static NibbleStatus first_outside(const NibbleSignal *signals, size_t n, const double *values, int in_step,
                                  NibbleReport *r)
{
    for (size_t i = 0; values && i < n; ++i)
        if (outside(&signals[i].limits, values[i]))
            return range_exit(&signals[i], values[i], in_step, r);
    return NIBBLE_OK;
}

NibbleStatus instance_check_ranges(const Instance *c, const double *x, const double *u, const double *y,
                                   int in_step, NibbleReport *r)
{
    const NibbleUnit *unit = c->unit;
    NibbleStatus status = first_outside(unit->states, unit->n_states, x, in_step, r);
    if (status == NIBBLE_OK)
        status = first_outside(unit->inputs, unit->n_inputs, u, in_step, r);
    if (status == NIBBLE_OK)
        status = first_outside(unit->outputs, unit->n_outputs, y, in_step, r);
    return status;
}

NibbleStatus instance_check_step(const Instance *c, double t, double h, NibbleReport *r)
{
    const NibbleUnit *u = c->unit;
    if (!(isfinite(h) && h > 0.0 && h <= u->max_communication_step))
        return nibble_invalid_value(r, "communicationStepSize", h, "a finite number > 0 s and <= %g s",
                                    u->max_communication_step);
    if (!isfinite(t))
        return nibble_invalid_value(r, "currentCommunicationPoint", t, "a finite number");
    const double reached = c->header->time;
    if (t < reached - 1e-9 * fmax(1.0, fabs(reached))) { /* a host's rounding of its own time is no step back */
        char shown[40];
        nibble_float_repr(reached, shown, sizeof shown);
        return nibble_invalid_value(r, "currentCommunicationPoint", t,
                                    ">= %s s, the time the instance has reached (a step cannot start before it)",
                                    shown);
    }
    if (u->max_substep_parameter >= 0) {
        const double max_substep = c->real[u->max_substep_parameter];
        const double count = ceil(h / max_substep - 1e-9); /* nibble_substep_count */
        if (count > (double)u->max_substeps)
            return nibble_report(r, NIBBLE_INVALID,
                                 "a communication step of %g s needs %.0f substeps of max_substep = %g s, more than"
                                 " the %ld one step may take: use a shorter step or a larger max_substep",
                                 h, count, max_substep, u->max_substeps);
    }
    return NIBBLE_OK;
}

fmi2Status instance_initial_values(Instance *c, const char *call)
{
    if (c->phase != PHASE_INSTANTIATED && c->phase != PHASE_INITIALIZATION)
        return fmi2OK;
    if (!c->initial_stale && instance_model_is_current(c))
        return fmi2OK;
    NibbleReport r;
    NibbleStatus status = instance_build_model(c, &r);
    if (status == NIBBLE_OK)
        status = instance_check_inputs(c, &r);
    if (status == NIBBLE_OK)
        status = c->unit->code->initial_state(c->model, c->header->time, c->u, c->scratch_x, &r);
    if (status == NIBBLE_OK)
        status = instance_compute_outputs_of(c, c->header->time, c->scratch_x, &r);
    if (status == NIBBLE_OK)
        status = instance_check_ranges(c, c->scratch_x, NULL, c->scratch_y, 0, &r);
    if (status != NIBBLE_OK)
        return instance_refuse(c, fmi2Error, "%s: %s: outputs cannot be computed in Initialization Mode: %s", call,
                               c->name, r.text);
    memcpy(c->x, c->scratch_x, c->unit->n_states * sizeof(double));
    memcpy(c->y, c->scratch_y, c->unit->n_outputs * sizeof(double));
    c->header->outputs_stale = 0;
    c->initial_stale = 0;
    return fmi2OK;
}

/* --- variable access -------------------------------------------------------------------------------- */

const NibbleVariable *instance_find_variable(Instance *c, fmi2ValueReference vr, NibbleType type, const char *call)
{
    static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};
    if (vr >= c->unit->n_variables) {
        instance_refuse(c, fmi2Error, "%s: no variable has value reference %u", call, vr);
        return NULL;
    }
    const NibbleVariable *v = &c->unit->variables[vr];
    if (v->type != type) {
        instance_refuse(c, fmi2Error, "%s: variable %s (value reference %u) is of type %s", call, v->name, vr,
                        TYPE_NAMES[v->type]);
        return NULL;
    }
    return v;
}

fmi2Status instance_check_settable(Instance *c, const NibbleVariable *v, const char *call)
{
    if (v->causality == NIBBLE_OUTPUT || v->causality == NIBBLE_STATE)
        return instance_refuse(c, fmi2Error, "%s: %s is %s and cannot be set", call, v->name,
                               v->causality == NIBBLE_OUTPUT ? "an output" : "a calculated local variable");
    if (v->causality == NIBBLE_PARAMETER && !v->tunable &&
        (c->phase == PHASE_STEP || c->phase == PHASE_TERMINATED))
        return instance_refuse(c, fmi2Error, "%s: %s is a fixed parameter and cannot change after initialization",
                               call, v->name);
    if (c->phase == PHASE_ERROR)
        return instance_refuse(c, fmi2Error, "%s: the instance is in the error state", call);
    return fmi2OK;
}
