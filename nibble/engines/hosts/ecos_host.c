/* Runs an SSP in Ecos (libecosc.so, C API) as a non-Python FMI host.
 * Spec file lines: "set R|I|B <identifier> <value>" then "rec <identifier>"; the output file gets
 * float64 rows [time, recorded...] for t = 0, h, ..., n*h. */
#include "host_common.h"

int main(int argc, char** argv) {
    if (argc != 7) { fprintf(stderr, "usage: %s LIBECOSC SSP STEP N_STEPS SPEC OUT\n", argv[0]); return 1; }
    open_library(argv[1], "ecos_last_error_msg");
    ((void (*)(const char*))sym("ecos_set_log_level"))("warn");
    double step = strtod(argv[3], NULL);
    long n_steps = strtol(argv[4], NULL, 10);
    void* sim = ((void* (*)(const char*, double))sym("ecos_simulation_create_from_ssp"))(argv[2], step);
    if (!sim) fail("loading", argv[2]);
    bool (*set_real)(void*, const char*, double) = sym("ecos_simulation_set_real");
    bool (*set_int)(void*, const char*, int) = sym("ecos_simulation_set_integer");
    bool (*set_bool)(void*, const char*, bool) = sym("ecos_simulation_set_bool");
    bool (*get_real)(void*, const char*, double*) = sym("ecos_simulation_get_real");
    double (*do_step)(void*, size_t) = sym("ecos_simulation_step");

    FILE* spec = fopen(argv[5], "r");
    if (!spec) { perror(argv[5]); leave(1); }
    char kind[8], type[8], id[2048], value[256];
    char** record = NULL;
    size_t n_record = 0;
    while (fscanf(spec, "%7s", kind) == 1) {
        if (strcmp(kind, "set") == 0 && fscanf(spec, "%7s %2047s %255s", type, id, value) == 3) {
            bool ok = type[0] == 'R' ? set_real(sim, id, strtod(value, NULL))
                    : type[0] == 'I' ? set_int(sim, id, (int)strtol(value, NULL, 10))
                    : set_bool(sim, id, strcmp(value, "1") == 0);
            if (!ok) fail("setting", id);
        } else if (strcmp(kind, "rec") == 0 && fscanf(spec, "%2047s", id) == 1) {
            record = realloc(record, (n_record + 1) * sizeof(char*));
            record[n_record++] = strdup(id);
        } else { fprintf(stderr, "malformed spec file %s\n", argv[5]); leave(1); }
    }
    fclose(spec);

    FILE* out = fopen(argv[6], "wb");
    if (!out) { perror(argv[6]); leave(1); }
    double* row = malloc((n_record + 1) * sizeof(double));
    if (!((bool (*)(void*, double, const char*))sym("ecos_simulation_init"))(sim, 0.0, NULL))
        fail("initialising", argv[2]);
    double started = 0.0;
    for (long k = 0; k <= n_steps; ++k) {
        if (k == 1) started = monotonic_seconds(); /* stepping time: steps 1..n with their reads */
        row[0] = k == 0 ? 0.0 : do_step(sim, 1);
        for (size_t i = 0; i < n_record; ++i)
            if (!get_real(sim, record[i], &row[i + 1])) fail("reading", record[i]);
        if (fwrite(row, sizeof(double), n_record + 1, out) != n_record + 1) { perror(argv[6]); leave(1); }
    }
    if (n_steps > 0) printf("stepping_seconds %.9f\n", monotonic_seconds() - started);
    if (fclose(out) != 0) { perror(argv[6]); leave(1); }
    if (!((bool (*)(void*))sym("ecos_simulation_terminate"))(sim)) fail("terminating", argv[2]);
    ((void (*)(void*))sym("ecos_simulation_destroy"))(sim);
    leave(0);
}
