/* libFuzzer target: a sequence of FMI calls on one native unit, as a careless or hostile host
 * makes them (fuzz/README.md). Each byte picks a call, the following bytes its arguments: values
 * set (NaN, infinities, range edges, any double), steps of any length from any time, FMU states
 * taken, restored, serialized and read back (sometimes corrupted), resets, re-initialization,
 * debug logging with unknown categories, NULL arrays. ASan and UBSan report memory and undefined
 * behaviour; the logger aborts on a message that is not a safe printf format. */
#include "fuzz_common.h"

#define SLOTS 3
#define MAX_CALLS 48

typedef struct {
    fmi2Component c;
    fmi2FMUstate slot[SLOTS];
    double time; /* where the host believes the instance is */
} Host;

static void set_reals(Host *h, Bytes *b)
{
    fmi2ValueReference vr[4];
    fmi2Real value[4];
    const size_t n = 1 + take_u8(b) % 4;
    for (size_t k = 0; k < n; ++k) {
        vr[k] = take_u8(b) % (FUZZ_N_VARIABLES + 2); /* now and then no variable at all */
        value[k] = take_value(b);
    }
    fmi2SetReal(h->c, vr, n, value);
}

/* every variable read one by one (of the wrong type: refused), and all outputs and states checked */
static void get_all_reals(Host *h)
{
    for (fmi2ValueReference vr = 0; vr < FUZZ_N_VARIABLES; ++vr) {
        fmi2Real value;
        fmi2GetReal(h->c, &vr, 1, &value);
    }
    check_calculated(h->c);
}

static void step(Host *h, Bytes *b)
{
    const uint8_t how = take_u8(b);
    const double start = how & 1 ? take_value(b) : h->time;
    const double size = how & 2 ? take_value(b) : 1e-3 * (1 + how % 8);
    if (fmi2DoStep(h->c, start, size, fmi2False) == fmi2OK) {
        h->time = start + size;
        check_calculated(h->c);
    }
}

static void round_trip(Host *h, Bytes *b)
{
    const int k = take_u8(b) % SLOTS;
    size_t size = 0;
    if (!h->slot[k] || fmi2SerializedFMUstateSize(h->c, h->slot[k], &size) != fmi2OK || size > 1 << 16)
        return;
    fmi2Byte *buffer = malloc(size);
    if (!buffer)
        return;
    if (fmi2SerializeFMUstate(h->c, h->slot[k], buffer, size) == fmi2OK) {
        const uint8_t flips = take_u8(b) % 4; /* some bytes corrupted, some lengths wrong */
        for (uint8_t f = 0; f < flips; ++f)
            buffer[take_u32(b) % size] ^= (fmi2Byte)take_u8(b);
        const size_t length = take_u8(b) < 32 ? size - take_u8(b) % (size + 1) : size;
        fmi2DeSerializeFMUstate(h->c, buffer, length, &h->slot[(k + 1) % SLOTS]);
    }
    free(buffer);
}

static void debug_logging(Host *h, Bytes *b)
{
    static const char *const NAMES[] = {"logAll", "logStatusError", "logStatusDiscard", "unknown%s", ""};
    const char *categories[3];
    const size_t n = take_u8(b) % 4;
    for (size_t k = 0; k < n; ++k)
        categories[k] = NAMES[take_u8(b) % 5];
    fmi2SetDebugLogging(h->c, take_u8(b) & 1, n, take_u8(b) & 1 ? categories : NULL);
}

static void other_types(Host *h, Bytes *b)
{
    fmi2ValueReference vr = take_u8(b) % (FUZZ_N_VARIABLES + 2);
    fmi2Integer integer = (fmi2Integer)take_u32(b);
    fmi2Boolean boolean = (fmi2Boolean)(take_u8(b) % 3);
    fmi2String string = "%s%n";
    switch (take_u8(b) % 6) {
    case 0: fmi2SetInteger(h->c, &vr, 1, &integer); break;
    case 1: fmi2GetInteger(h->c, &vr, 1, &integer); break;
    case 2: fmi2SetBoolean(h->c, &vr, 1, &boolean); break;
    case 3: fmi2GetBoolean(h->c, &vr, 1, &boolean); break;
    case 4: fmi2SetString(h->c, &vr, 1, &string); break;
    default: fmi2GetReal(h->c, NULL, 2, NULL); break; /* NULL arrays */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    Bytes b = {data, size, 0};
    Host h = {fuzz_instance(&b, 1), {NULL}, 0.0};
    if (!h.c)
        return 0;
    for (int call = 0; call < MAX_CALLS && b.at < b.size; ++call) {
        switch (take_u8(&b) % 14) {
        case 0: set_reals(&h, &b); break;
        case 1: get_all_reals(&h); break;
        case 2: step(&h, &b); break;
        case 3: fmi2GetFMUstate(h.c, &h.slot[take_u8(&b) % SLOTS]); break;
        case 4: {
            const int k = take_u8(&b) % SLOTS;
            if (h.slot[k] && fmi2SetFMUstate(h.c, h.slot[k]) == fmi2OK)
                fmi2GetRealStatus(h.c, fmi2LastSuccessfulTime, &h.time);
            break;
        }
        case 5: fmi2FreeFMUstate(h.c, &h.slot[take_u8(&b) % SLOTS]); break;
        case 6: round_trip(&h, &b); break;
        case 7:
            fmi2Reset(h.c);
            h.time = 0.0;
            break;
        case 8: /* initialise again, from a time of the input's choosing */
            h.time = take_value(&b);
            fmi2SetupExperiment(h.c, fmi2False, 0.0, h.time, fmi2False, 0.0);
            fmi2EnterInitializationMode(h.c);
            set_reals(&h, &b);
            get_all_reals(&h); /* outputs read in Initialization Mode */
            fmi2ExitInitializationMode(h.c);
            break;
        case 9: debug_logging(&h, &b); break;
        case 10: other_types(&h, &b); break;
        case 11: fmi2Terminate(h.c); break;
        case 12: {
            fmi2Status status;
            fmi2GetStatus(h.c, fmi2DoStepStatus, &status);
            fmi2GetRealStatus(h.c, (fmi2StatusKind)(take_u8(&b) % 5), &h.time);
            break;
        }
        default: fmi2CancelStep(h.c); break;
        }
    }
    for (int k = 0; k < SLOTS; ++k)
        if (h.slot[k])
            fmi2FreeFMUstate(h.c, &h.slot[k]);
    fmi2FreeInstance(h.c);
    return 0;
}
