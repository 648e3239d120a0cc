/* libFuzzer target: FMU-state deserialisation of one native unit (fuzz/README.md). The bytes after
 * the first are either a whole serialized state (first byte odd: header, GUID, size and block as
 * they come) or the block of one (first byte even: put behind the header of a real state of this
 * FMU, so that the fuzzer reaches the values however the GUID changes). A state the FMU accepts is
 * restored, stepped, read (no output or state outside its range with fmi2OK) and serialized again. */
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    Bytes none = {NULL, 0, 0};
    fmi2Component c = fuzz_instance(&none, 1);
    if (!c)
        return 0;
    fmi2FMUstate real = NULL, state = NULL;
    size_t real_size = 0;
    fmi2Byte *buffer = NULL;
    if (fmi2GetFMUstate(c, &real) != fmi2OK || fmi2SerializedFMUstateSize(c, real, &real_size) != fmi2OK)
        abort(); /* a fresh instance always has a state */
    size_t length = size - 1;
    if (data[0] & 1) {
        buffer = malloc(length ? length : 1);
        memcpy(buffer, data + 1, length);
    } else { /* the header of a real state, then the fuzzed block (cut or zero-padded to its size) */
        buffer = calloc(real_size, 1);
        fmi2SerializeFMUstate(c, real, buffer, real_size);
        const size_t header = real_size > 88 ? 88 : real_size;
        const size_t block = length < real_size - header ? length : real_size - header;
        memset(buffer + header, 0, real_size - header);
        memcpy(buffer + header, data + 1, block);
        length = real_size;
    }
    if (fmi2DeSerializeFMUstate(c, buffer, length, &state) == fmi2OK) {
        if (fmi2SetFMUstate(c, state) == fmi2OK) {
            fmi2Real time = 0.0;
            fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &time);
            check_calculated(c);
            if (fmi2DoStep(c, time, 1e-3, fmi2False) == fmi2OK)
                check_calculated(c);
            size_t again = 0;
            if (fmi2SerializedFMUstateSize(c, state, &again) != fmi2OK || again != real_size)
                abort(); /* an accepted state serializes to the size of any other */
        }
        fmi2FreeFMUstate(c, &state);
    }
    free(buffer);
    fmi2FreeFMUstate(c, &real);
    fmi2FreeInstance(c);
    return 0;
}
