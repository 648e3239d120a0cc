/* A minimal FMI 2.0 Co-Simulation host with no Python in the process: loads an FMU's binary,
 * runs it and frees it, then exits 0 if every call succeeded (nibble.bench.native_speed times the
 * units with it; tests/native checks with it that the native FMUs need nothing but libc and libm,
 * and, compiled for Windows and run under wine, that their win64 DLLs step as their linux64 builds).
 *
 *   fmi_host <library> <guid> <steps> <step size> [vr=value ...] [-- vr=value ...] [out=vr ...] [trace]
 *
 * Values before the first "--" are set in initialization mode (Real parameters), the ones after
 * it (the inputs) before every step. Prints the wall time per fmi2DoStep in microseconds and
 * the value of every variable listed with "out=vr" (with "trace", after every step of the first
 * instance too, as "step <i> vr <vr> <value>"). Several instances run interleaved (the
 * environment variable-free, multi-instance check of tests/native). The resource location passed
 * to fmi2Instantiate is the FMU's resources/ folder (the library's ../../resources). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define open_library(path) LoadLibraryA(path)
#define library_symbol(library, name) ((void *)GetProcAddress(library, name))
#define close_library(library) FreeLibrary(library)

static const char *library_error(void)
{
    static char text[64];
    snprintf(text, sizeof text, "LoadLibrary failed (error %lu)", (unsigned long)GetLastError());
    return text;
}

static double wall_seconds(void)
{
    LARGE_INTEGER frequency, count;
    QueryPerformanceFrequency(&frequency);
    QueryPerformanceCounter(&count);
    return (double)count.QuadPart / (double)frequency.QuadPart;
}

static double cpu_seconds(void)
{
    FILETIME created, exited, kernel, user;
    GetProcessTimes(GetCurrentProcess(), &created, &exited, &kernel, &user);
    return 1e-7 * (double)(((unsigned long long)user.dwHighDateTime << 32) | user.dwLowDateTime);
}
#else
#include <dlfcn.h>
#include <time.h>
typedef void *Library;
#define open_library(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define library_symbol(library, name) dlsym(library, name)
#define close_library(library) dlclose(library)
#define library_error() dlerror()

static double clock_seconds(clockid_t clock)
{
    struct timespec now;
    clock_gettime(clock, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}
#define wall_seconds() clock_seconds(CLOCK_MONOTONIC)
#define cpu_seconds() clock_seconds(CLOCK_PROCESS_CPUTIME_ID)
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

#define LOAD(name)                                                                    \
    name##TYPE *name = (name##TYPE *)library_symbol(library, #name);                   \
    if (!name) {                                                                      \
        fprintf(stderr, "missing %s\n", #name);                                       \
        return 2;                                                                     \
    }

#define CHECK(call)                                                                   \
    if ((call) != fmi2OK) {                                                           \
        fprintf(stderr, "%s failed\n", #call);                                        \
        return 3;                                                                     \
    }

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s library guid steps step [vr=value ...] [-- vr=value ...] [out=vr ...]\n", argv[0]);
        return 1;
    }
    Library library = open_library(argv[1]);
    if (!library) {
        fprintf(stderr, "%s: %s\n", argv[1], library_error());
        return 2;
    }
    LOAD(fmi2Instantiate)
    LOAD(fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode)
    LOAD(fmi2SetReal)
    LOAD(fmi2GetReal)
    LOAD(fmi2DoStep)
    LOAD(fmi2Terminate)
    LOAD(fmi2FreeInstance)
    const long steps = atol(argv[3]);
    const double h = atof(argv[4]);
    fmi2ValueReference init_vr[64], step_vr[64], out_vr[64];
    fmi2Real init_value[64], step_value[64], out_value[64];
    size_t n_init = 0, n_step = 0, n_out = 0;
    int after_separator = 0, trace = 0;
    for (int i = 5; i < argc; ++i) {
        if (strcmp(argv[i], "--") == 0) {
            after_separator = 1;
        } else if (strcmp(argv[i], "trace") == 0) {
            trace = 1;
        } else if (strncmp(argv[i], "out=", 4) == 0 && n_out < 64) {
            out_vr[n_out++] = (fmi2ValueReference)atoi(argv[i] + 4);
        } else {
            char *eq = strchr(argv[i], '=');
            if (!eq)
                return 1;
            if (after_separator && n_step < 64) {
                step_vr[n_step] = (fmi2ValueReference)atoi(argv[i]);
                step_value[n_step++] = atof(eq + 1);
            } else if (n_init < 64) {
                init_vr[n_init] = (fmi2ValueReference)atoi(argv[i]);
                init_value[n_init++] = atof(eq + 1);
            }
        }
    }
    char resources[4096];
    /* file:///C:/... for a Windows path (drive letter, backslashes), file:///... for a POSIX one */
    snprintf(resources, sizeof resources, "file://%s%s", argv[1][0] == '/' ? "" : "/", argv[1]);
    for (char *p = resources; *p; ++p)
        if (*p == '\\')
            *p = '/';
    for (int up = 0; up < 3; ++up) { /* strip /<Model>.so, /linux64, /binaries */
        char *slash = strrchr(resources, '/');
        if (slash)
            *slash = '\0';
    }
    strncat(resources, "/resources", sizeof resources - strlen(resources) - 1);
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    enum { INSTANCES = 2 };
    fmi2Component c[INSTANCES];
    for (int k = 0; k < INSTANCES; ++k) {
        c[k] = fmi2Instantiate(k ? "second" : "first", fmi2CoSimulation, argv[2], resources, &callbacks, fmi2False, fmi2True);
        if (!c[k]) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 3;
        }
        CHECK(fmi2SetupExperiment(c[k], fmi2False, 0.0, 0.0, fmi2False, 0.0))
        CHECK(fmi2EnterInitializationMode(c[k]))
        CHECK(fmi2SetReal(c[k], init_vr, n_init, init_value))
        CHECK(fmi2SetReal(c[k], step_vr, n_step, step_value))
        CHECK(fmi2ExitInitializationMode(c[k]))
    }
    const double start = wall_seconds(), cpu_start = cpu_seconds();
    for (long i = 0; i < steps; ++i) {
        for (int k = 0; k < INSTANCES; ++k) {
            CHECK(fmi2SetReal(c[k], step_vr, n_step, step_value))
            CHECK(fmi2DoStep(c[k], (double)i * h, h, fmi2True))
        }
        if (trace) {
            CHECK(fmi2GetReal(c[0], out_vr, n_out, out_value))
            for (size_t j = 0; j < n_out; ++j)
                printf("step %ld vr %u %.17g\n", i, out_vr[j], out_value[j]);
        }
    }
    const double cpu = cpu_seconds() - cpu_start, wall = wall_seconds() - start;
    printf("us_per_step %.4f\n", 1e6 * wall / (double)(steps * INSTANCES));
    printf("cpu_us_per_step %.4f\n", 1e6 * cpu / (double)(steps * INSTANCES));
    fflush(stdout); /* before any library teardown */
    for (int k = 0; k < INSTANCES; ++k) {
        CHECK(fmi2GetReal(c[k], out_vr, n_out, out_value))
        for (size_t j = 0; j < n_out; ++j)
            printf("instance %d vr %u %.17g\n", k, out_vr[j], out_value[j]);
        CHECK(fmi2Terminate(c[k]))
        fmi2FreeInstance(c[k]);
    }
    close_library(library);
    return 0;
}
