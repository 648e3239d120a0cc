/* FMU state of the FMI 2.0 runtime: get, set, free, serialize. A state is a copy of the instance's
 * dynamic block (t, x, u, y, parameters): a rollback restores the unit exactly. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "nibble_instance.h"

#define STATE_MAGIC 0x4e424c53u /* "NBLS" */
static const char SERIAL_MAGIC[16] = "nibble-fmustate";

typedef struct {
    uint32_t magic;
    const NibbleUnit *unit;
    size_t size;
    double data[]; /* a copy of the dynamic block (doubles first, so aligned) */
} Snapshot;

static Snapshot *new_snapshot(const Instance *c)
{
    Snapshot *s = malloc(sizeof *s + c->block_size);
    if (!s)
        return NULL;
    s->magic = STATE_MAGIC;
    s->unit = c->unit;
    s->size = c->block_size;
    return s;
}

/* The state if it is one of this instance's unit (NULL after refusing; NULL for no instance). */
static const Snapshot *valid_snapshot(Instance *c, fmi2FMUstate state, const char *call)
{
    const Snapshot *s = state;
    if (!c)
        return NULL;
    if (!s || s->magic != STATE_MAGIC || s->unit != c->unit || s->size != c->block_size) {
        instance_refuse(c, fmi2Error, "%s: not an FMU state of this %s FMU", call, c->unit->model_name);
        return NULL;
    }
    return s;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (!state)
        return instance_refuse(c, fmi2Error, "fmi2GetFMUstate: state is NULL");
    Snapshot *s = *state ? (Snapshot *)valid_snapshot(c, *state, "fmi2GetFMUstate") : new_snapshot(c);
    if (!s)
        return *state ? fmi2Error : instance_refuse(c, fmi2Error, "fmi2GetFMUstate: out of memory");
    memcpy(s->data, c->block, c->block_size);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    Instance *c = component;
    const Snapshot *s = valid_snapshot(c, state, "fmi2SetFMUstate");
    if (!s)
        return fmi2Error;
    memcpy(c->block, s->data, c->block_size);
    c->initial_stale = 1;
    if (c->phase == PHASE_STEP && !instance_model_is_current(c)) { /* the state holds other parameter values */
        NibbleReport r;
        if (instance_build_model(c, &r) != NIBBLE_OK)
            return instance_fail(c, "cannot restore FMU state", r.text);
    }
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    Instance *c = component;
    if (!c || !state)
        return fmi2Error;
    if (*state && !valid_snapshot(c, *state, "fmi2FreeFMUstate"))
        return fmi2Error;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

/* The first value of a block (as the instance lays it out) that no instance can hold: a number that
 * is not finite, a Boolean other than 0 or 1, a state, input or output outside its physical range. */
static NibbleStatus check_block(const Instance *c, const unsigned char *block, NibbleReport *r)
{
    const NibbleUnit *u = c->unit;
    const DynamicHeader *header = (const DynamicHeader *)block;
    const double *x = (const double *)(block + ((const unsigned char *)c->x - c->block));
    const double *in = (const double *)(block + ((const unsigned char *)c->u - c->block));
    const double *y = (const double *)(block + ((const unsigned char *)c->y - c->block));
    const double *real = (const double *)(block + ((const unsigned char *)c->real - c->block));
    const int *boolean = (const int *)(block + ((const unsigned char *)c->boolean - c->block));
    if (!isfinite(header->time))
        return nibble_invalid_value(r, "time", header->time, "a finite number");
    const struct {
        const NibbleSignal *signals;
        size_t n;
        const double *values;
    } signals[] = {{u->states, u->n_states, x}, {u->inputs, u->n_inputs, in}, {u->outputs, u->n_outputs, y}};
    for (size_t k = 0; k < sizeof signals / sizeof signals[0]; ++k)
        for (size_t i = 0; i < signals[k].n; ++i)
            if (!isfinite(signals[k].values[i]))
                return nibble_invalid_value(r, signals[k].signals[i].name, signals[k].values[i], "a finite number");
    for (size_t i = 0; i < u->n_real; ++i)
        if (!isfinite(real[i]))
            return nibble_invalid_value(r, u->real_parameters[i].declared.name, real[i], "a finite number");
    for (size_t i = 0; i < u->n_boolean; ++i)
        if (boolean[i] != 0 && boolean[i] != 1)
            return nibble_report(r, NIBBLE_INVALID, "%s = %d is invalid: it must be 0 or 1",
                                 u->boolean_parameters[i].declared.name, boolean[i]);
    if (header->outputs_stale != 0 && header->outputs_stale != 1)
        return nibble_report(r, NIBBLE_INVALID, "outputs_stale = %d is invalid: it must be 0 or 1",
                             header->outputs_stale);
    return instance_check_ranges(c, x, in, y, 0, r);
}

/* Serialized: magic (16 bytes), GUID (64 bytes, NUL-padded), block size (uint64), the block. */
#define SERIAL_GUID_SIZE 64
#define SERIAL_HEADER_SIZE (16 + SERIAL_GUID_SIZE + 8)

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size)
{
    Instance *c = component;
    if (!size || !valid_snapshot(c, state, "fmi2SerializedFMUstateSize"))
        return fmi2Error;
    *size = SERIAL_HEADER_SIZE + c->block_size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte serializedState[],
                                 size_t size)
{
    Instance *c = component;
    const Snapshot *s = valid_snapshot(c, state, "fmi2SerializeFMUstate");
    if (!s)
        return fmi2Error;
    if (!serializedState)
        return instance_refuse(c, fmi2Error, "fmi2SerializeFMUstate: serializedState is NULL");
    if (size < SERIAL_HEADER_SIZE + s->size)
        return instance_refuse(c, fmi2Error, "fmi2SerializeFMUstate: buffer of %lu bytes, %lu needed",
                               (unsigned long)size, (unsigned long)(SERIAL_HEADER_SIZE + s->size));
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, c->unit->guid, SERIAL_GUID_SIZE - 1);
    uint64_t block_size = s->size;
    memcpy(serializedState, SERIAL_MAGIC, 16);
    memcpy(serializedState + 16, guid, SERIAL_GUID_SIZE);
    memcpy(serializedState + 16 + SERIAL_GUID_SIZE, &block_size, 8);
    memcpy(serializedState + SERIAL_HEADER_SIZE, s->data, s->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state)
{
    Instance *c = component;
    if (!c)
        return fmi2Error;
    if (!state || (!serializedState && size > 0))
        return instance_refuse(c, fmi2Error, "fmi2DeSerializeFMUstate: %s is NULL",
                               state ? "serializedState" : "state");
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, c->unit->guid, SERIAL_GUID_SIZE - 1);
    uint64_t block_size = 0;
    if (size >= SERIAL_HEADER_SIZE)
        memcpy(&block_size, serializedState + 16 + SERIAL_GUID_SIZE, 8);
    if (size != SERIAL_HEADER_SIZE + c->block_size || memcmp(serializedState, SERIAL_MAGIC, 16) != 0 ||
        memcmp(serializedState + 16, guid, SERIAL_GUID_SIZE) != 0 || block_size != c->block_size)
        return instance_refuse(c, fmi2Error,
                               "fmi2DeSerializeFMUstate: not a serialized state of this %s FMU (GUID %s)",
                               c->unit->model_name, c->unit->guid);
    /* checked in an aligned copy before any state is touched: the bytes come from outside */
    unsigned char *block = malloc(c->block_size);
    if (!block)
        return instance_refuse(c, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(block, serializedState + SERIAL_HEADER_SIZE, c->block_size);
    NibbleReport r;
    if (check_block(c, block, &r) != NIBBLE_OK) {
        free(block);
        return instance_refuse(c, fmi2Error, "fmi2DeSerializeFMUstate: %s: cannot restore FMU state: %s", c->name,
                               r.text);
    }
    Snapshot *s = *state ? (Snapshot *)valid_snapshot(c, *state, "fmi2DeSerializeFMUstate") : new_snapshot(c);
    if (s)
        memcpy(s->data, block, c->block_size);
    free(block);
    if (!s)
        return fmi2Error;
    *state = s;
    return fmi2OK;
}
