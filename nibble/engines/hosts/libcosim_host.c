/* Runs an SSP in libcosim (libcosimc.so, C API) as a non-Python FMI host.
 * Spec file lines: "set R|I|B <component> <value reference> <value>" then
 * "rec <component> <value reference>"; output as for Ecos, times from libcosim's observer. */
#include "host_common.h"

typedef struct { char name[1024]; int index; } slave_info;

static int slave_index(slave_info* infos, int n, const char* name) {
    for (int i = 0; i < n; ++i)
        if (strcmp(infos[i].name, name) == 0) return infos[i].index;
    fprintf(stderr, "the SSP has no component named %s\n", name);
    leave(2);
}

int main(int argc, char** argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: %s LIBCOSIMC SSP STEP_NS N_STEPS SPEC OUT\n", argv[0]);
        return 1;
    }
    open_library(argv[1], "cosim_last_error_message");
    ((int (*)(void))sym("cosim_log_setup_simple_console_logging"))();
    ((void (*)(int))sym("cosim_log_set_output_level"))(3); /* warning */
    int64_t step_ns = strtoll(argv[3], NULL, 10);
    long n_steps = strtol(argv[4], NULL, 10);
    void* ex = ((void* (*)(const char*, bool, int64_t, int64_t))sym("cosim_ssp_fixed_step_execution_create"))(
        argv[2], true, 0, step_ns);
    if (!ex) fail("loading", argv[2]);
    int n_slaves = (int)((size_t (*)(void*))sym("cosim_execution_get_num_slaves"))(ex);
    slave_info* infos = calloc(n_slaves, sizeof(slave_info));
    int (*get_infos)(void*, slave_info*, size_t) = sym("cosim_execution_get_slave_infos");
    if (get_infos(ex, infos, n_slaves) < 0) fail("listing components of", argv[2]);
    int (*set_real)(void*, int, uint32_t, double) = sym("cosim_execution_set_real_initial_value");
    int (*set_int)(void*, int, uint32_t, int) = sym("cosim_execution_set_integer_initial_value");
    int (*set_bool)(void*, int, uint32_t, bool) = sym("cosim_execution_set_boolean_initial_value");
    void* observer = ((void* (*)(size_t))sym("cosim_buffered_time_series_observer_create"))(n_steps + 1);
    if (!observer || ((int (*)(void*, void*))sym("cosim_execution_add_observer"))(ex, observer) < 0)
        fail("creating the observer for", argv[2]);
    int (*observe)(void*, int, int, uint32_t) = sym("cosim_observer_start_observing");

    FILE* spec = fopen(argv[5], "r");
    if (!spec) { perror(argv[5]); leave(1); }
    char kind[8], type[8], component[1024], value[256];
    unsigned vr;
    int* rec_slave = NULL;
    uint32_t* rec_vr = NULL;
    size_t n_record = 0;
    while (fscanf(spec, "%7s", kind) == 1) {
        if (strcmp(kind, "set") == 0
            && fscanf(spec, "%7s %1023s %u %255s", type, component, &vr, value) == 4) {
            int s = slave_index(infos, n_slaves, component);
            int rc = type[0] == 'R' ? set_real(ex, s, vr, strtod(value, NULL))
                   : type[0] == 'I' ? set_int(ex, s, vr, (int)strtol(value, NULL, 10))
                   : set_bool(ex, s, vr, strcmp(value, "1") == 0);
            if (rc < 0) fail("setting a parameter of", component);
        } else if (strcmp(kind, "rec") == 0 && fscanf(spec, "%1023s %u", component, &vr) == 2) {
            rec_slave = realloc(rec_slave, (n_record + 1) * sizeof(int));
            rec_vr = realloc(rec_vr, (n_record + 1) * sizeof(uint32_t));
            rec_slave[n_record] = slave_index(infos, n_slaves, component);
            rec_vr[n_record] = vr;
            if (observe(observer, rec_slave[n_record], 0 /* real */, vr) < 0) fail("observing", component);
            ++n_record;
        } else { fprintf(stderr, "malformed spec file %s\n", argv[5]); leave(1); }
    }
    fclose(spec);

    double started = monotonic_seconds();
    if (((int (*)(void*, size_t))sym("cosim_execution_step"))(ex, n_steps) < 0) fail("stepping", argv[2]);
    printf("stepping_seconds %.9f\n", monotonic_seconds() - started);

    size_t n_rows = n_steps + 1;
    double* table = calloc(n_rows * (n_record + 1), sizeof(double));
    double* values = calloc(n_rows, sizeof(double));
    int64_t* steps = calloc(n_rows, sizeof(int64_t));
    int64_t* times = calloc(n_rows, sizeof(int64_t));
    int64_t (*samples)(void*, int, uint32_t, int64_t, size_t, double*, int64_t*, int64_t*) =
        sym("cosim_observer_slave_get_real_samples");
    for (size_t i = 0; i < n_record; ++i) {
        int64_t got = samples(observer, rec_slave[i], rec_vr[i], 0, n_rows, values, steps, times);
        if (got != (int64_t)n_rows) {
            fprintf(stderr, "libcosim returned %lld of %zu samples\n", (long long)got, n_rows);
            leave(2);
        }
        for (size_t k = 0; k < n_rows; ++k) {
            if (steps[k] != (int64_t)k) {
                fprintf(stderr, "sample %zu is of step %lld\n", k, (long long)steps[k]);
                leave(2);
            }
            table[k * (n_record + 1)] = times[k] * 1e-9;
            table[k * (n_record + 1) + i + 1] = values[k];
        }
    }
    if (n_record == 0)
        for (size_t k = 0; k < n_rows; ++k) table[k] = k * step_ns * 1e-9;
    FILE* out = fopen(argv[6], "wb");
    if (!out || fwrite(table, sizeof(double), n_rows * (n_record + 1), out) != n_rows * (n_record + 1)
        || fclose(out) != 0) { perror(argv[6]); leave(1); }
    ((int (*)(void*))sym("cosim_observer_destroy"))(observer);
    ((int (*)(void*))sym("cosim_execution_destroy"))(ex);
    leave(0);
}
