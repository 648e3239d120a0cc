/* Several native FMUs linked statically into this one program, each compiled from its sources/
 * with FMI2_FUNCTION_PREFIX=<modelIdentifier>_ (sources/BUILD.txt), instantiated and stepped in
 * turn, their instances alive together.
 *
 *   static_host <steps> <step size> @<Model> <guid> [vr=value ...] [-- vr=value ...] [out=vr ...] @...
 *
 * As nibble/bench/fmi_host.c per unit: values before "--" are set in initialization mode, the
 * ones after it before every step; prints "<Model> vr <vr> <value>" for every "out=vr" after the
 * last step. Compile with -DUNITS='UNIT(Tire) UNIT(Steering) ...'. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define DECLARE(model, name) extern fmi2##name##TYPE model##_fmi2##name;
#define UNIT(model)                              \
    DECLARE(model, Instantiate)                  \
    DECLARE(model, SetupExperiment)              \
    DECLARE(model, EnterInitializationMode)      \
    DECLARE(model, ExitInitializationMode)       \
    DECLARE(model, SetReal)                      \
    DECLARE(model, GetReal)                      \
    DECLARE(model, DoStep)                       \
    DECLARE(model, FreeInstance)
UNITS
#undef UNIT

typedef struct {
    const char *model;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;
} Api;

#define UNIT(model)                                                                                      \
    {#model, model##_fmi2Instantiate, model##_fmi2SetupExperiment, model##_fmi2EnterInitializationMode, \
     model##_fmi2ExitInitializationMode, model##_fmi2SetReal, model##_fmi2GetReal, model##_fmi2DoStep,   \
     model##_fmi2FreeInstance},
static const Api apis[] = {UNITS};
#undef UNIT
enum { N_UNITS = sizeof apis / sizeof apis[0], MAX_VALUES = 64 };

typedef struct {
    const Api *api;
    fmi2Component component;
    fmi2ValueReference init_vr[MAX_VALUES], step_vr[MAX_VALUES], out_vr[MAX_VALUES];
    fmi2Real init_value[MAX_VALUES], step_value[MAX_VALUES];
    size_t n_init, n_step, n_out;
} Run;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

static const Api *api_of(const char *model)
{
    for (size_t i = 0; i < N_UNITS; ++i)
        if (strcmp(apis[i].model, model) == 0)
            return &apis[i];
    return NULL;
}

#define CHECK(call)                                       \
    if ((call) != fmi2OK) {                               \
        fprintf(stderr, "%s: %s failed\n", r->api->model, #call); \
        return 3;                                         \
    }

int main(int argc, char **argv)
{
    static Run runs[N_UNITS];
    size_t n_runs = 0;
    if (argc < 3)
        return 1;
    const long steps = atol(argv[1]);
    const double h = atof(argv[2]);
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    int after_separator = 0;
    for (int i = 3; i < argc; ++i) {
        if (argv[i][0] == '@') {
            if (n_runs == N_UNITS || i + 1 >= argc || !(runs[n_runs].api = api_of(argv[i] + 1))) {
                fprintf(stderr, "unknown or repeated unit %s\n", argv[i]);
                return 1;
            }
            Run *r = &runs[n_runs++];
            r->component = r->api->instantiate(r->api->model, fmi2CoSimulation, argv[++i], "", &callbacks,
                                               fmi2False, fmi2False);
            if (!r->component)
                return 3;
            after_separator = 0;
        } else if (n_runs == 0) {
            return 1;
        } else if (strcmp(argv[i], "--") == 0) {
            after_separator = 1;
        } else {
            Run *r = &runs[n_runs - 1];
            char *eq = strchr(argv[i], '=');
            if (strncmp(argv[i], "out=", 4) == 0 && r->n_out < MAX_VALUES) {
                r->out_vr[r->n_out++] = (fmi2ValueReference)atoi(argv[i] + 4);
            } else if (eq && after_separator && r->n_step < MAX_VALUES) {
                r->step_vr[r->n_step] = (fmi2ValueReference)atoi(argv[i]);
                r->step_value[r->n_step++] = atof(eq + 1);
            } else if (eq && r->n_init < MAX_VALUES) {
                r->init_vr[r->n_init] = (fmi2ValueReference)atoi(argv[i]);
                r->init_value[r->n_init++] = atof(eq + 1);
            } else {
                return 1;
            }
        }
    }
    for (size_t k = 0; k < n_runs; ++k) {
        Run *r = &runs[k];
        CHECK(r->api->setup_experiment(r->component, fmi2False, 0.0, 0.0, fmi2False, 0.0))
        CHECK(r->api->enter_initialization(r->component))
        CHECK(r->api->set_real(r->component, r->init_vr, r->n_init, r->init_value))
        CHECK(r->api->set_real(r->component, r->step_vr, r->n_step, r->step_value))
        CHECK(r->api->exit_initialization(r->component))
    }
    for (long i = 0; i < steps; ++i) {
        for (size_t k = 0; k < n_runs; ++k) {
            Run *r = &runs[k];
            CHECK(r->api->set_real(r->component, r->step_vr, r->n_step, r->step_value))
            CHECK(r->api->do_step(r->component, (double)i * h, h, fmi2True))
        }
    }
    for (size_t k = 0; k < n_runs; ++k) {
        Run *r = &runs[k];
        fmi2Real value[MAX_VALUES];
        CHECK(r->api->get_real(r->component, r->out_vr, r->n_out, value))
        for (size_t j = 0; j < r->n_out; ++j)
            printf("%s vr %u %.17g\n", r->api->model, r->out_vr[j], value[j]);
        r->api->free_instance(r->component);
    }
    return 0;
}
