/* What the two libFuzzer targets of the native FMUs share (fuzz/README.md): reading values from
 * the fuzzer's bytes, a host logger that formats each message as printf would, a complete
 * instantiation, and the check that no output or state comes back outside its declared range
 * with fmi2OK. Built by fuzz/run.py against one unit's staged sources and the fuzz_unit.h it
 * writes from the unit's declarations; only the FMI 2.0 API is used. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
/* FUZZ_GUID, FUZZ_N_VARIABLES and, per output and state, its value reference and declared range */
#include "fuzz_unit.h"

/* The fuzzer's bytes, consumed from the front; zeros once they run out. */
typedef struct {
    const uint8_t *data;
    size_t size, at;
} Bytes;

static uint8_t take_u8(Bytes *b)
{
    return b->at < b->size ? b->data[b->at++] : 0;
}

static uint32_t take_u32(Bytes *b)
{
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k)
        v = (v << 8) | take_u8(b);
    return v;
}

static double take_raw_double(Bytes *b)
{
    uint64_t bits = 0;
    for (int k = 0; k < 8; ++k)
        bits = (bits << 8) | take_u8(b);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* A value a host might pass: the edges of the declared ranges, steps, zeros, NaN and infinities,
 * or any double at all. */
static double take_value(Bytes *b)
{
    static const double INTERESTING[] = {
        0.0,  -0.0, 1.0,    -1.0,  1e-3, 4e-3,  0.1,    0.1000001, -0.1,  0.15,  0.7,   -0.7,  20.0,
        100.0, 2500.0, 1e4, 1e5,  -1e5,  1e6,    6500.0,    1e-5,  1e-9,  1e300, 5e-324, NAN,  INFINITY,
        -INFINITY,
    };
    const uint8_t kind = take_u8(b);
    if (kind < 160)
        return INTERESTING[kind % (sizeof INTERESTING / sizeof INTERESTING[0])];
    if (kind < 224)
        return (double)(int8_t)take_u8(b) * pow(10.0, (double)((int)take_u8(b) % 13 - 6));
    return take_raw_double(b);
}

/* A host logger as a C host writes it: the message is a printf format (FMI 2.0 sec. 2.1.5). A lone
 * '%' there would read arguments never passed, so it is a finding (the runtime writes '%%'). */
static void fuzz_logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    (void)environment, (void)instance, (void)status, (void)category;
    if (!message)
        abort();
    for (const char *p = message; *p; ++p) {
        if (*p == '%') {
            if (p[1] != '%')
                abort(); /* an unescaped conversion in a message */
            ++p;
        }
    }
    char text[2048];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
}

static const fmi2CallbackFunctions FUZZ_CALLBACKS = {fuzz_logger, calloc, free, NULL, NULL};

/* An instance named by the next bytes (any characters, '%' included), initialised at t = 0. */
static fmi2Component fuzz_instance(Bytes *b, int initialise)
{
    char name[17] = {0};
    const size_t length = take_u8(b) % sizeof name;
    for (size_t k = 0; k < length; ++k)
        name[k] = (char)(take_u8(b) | 1); /* never a NUL inside */
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, FUZZ_GUID, "file:///nowhere", &FUZZ_CALLBACKS,
                                      fmi2False, take_u8(b) & 1);
    if (c && initialise) {
        fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
    }
    return c;
}

/* Every output and state read with fmi2OK is a number within its declared range (a finding
 * otherwise: the unit returned an absurd value as a result). */
static void check_calculated(fmi2Component c)
{
    for (size_t k = 0; k < sizeof FUZZ_CALCULATED / sizeof FUZZ_CALCULATED[0]; ++k) {
        fmi2Real value;
        if (fmi2GetReal(c, &FUZZ_CALCULATED[k].vr, 1, &value) != fmi2OK)
            continue;
        if (isnan(value) || value < FUZZ_CALCULATED[k].minimum || value > FUZZ_CALCULATED[k].maximum) {
            fprintf(stderr, "fmi2OK with %s = %.17g, outside [%g, %g]\n", FUZZ_CALCULATED[k].name, value,
                    FUZZ_CALCULATED[k].minimum, FUZZ_CALCULATED[k].maximum);
            abort();
        }
    }
}

#endif /* FUZZ_COMMON_H */
