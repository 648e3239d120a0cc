/* Shared by the engine host programs: load the engine library, report failures, start Python,
 * leave without exit handlers. */
#ifndef NIBBLE_HOST_COMMON_H
#define NIBBLE_HOST_COMMON_H

#include <dlfcn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* Leave the process, flushing our output but running no exit handler. A pythonfmu 0.7.0 FMU
 * binary still loaded at exit releases its interpreter guard twice there (its C++ static
 * destructor, then its library destructor; docs/THIRD_PARTY_TOOLS.md, "Process exit"), and glibc
 * may abort the host after its work is done, depending on the heap layout (the toy FMUs without
 * their guard: at 2 of 61 lengths of TMPDIR). Our FMUs guard against it themselves; other
 * pythonfmu FMUs do not. Files are closed and the engine destroyed before this is called. */
static _Noreturn void leave(int status) {
    fflush(stdout);
    fflush(stderr);
    _exit(status);
}

static void* lib;
static const char* (*last_error)(void);

static void* sym(const char* name) {
    void* f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "%s not found in the engine library: %s\n", name, dlerror()); leave(3); }
    return f;
}

/* Wall clock for the stepping time the hosts print ("stepping_seconds S" on stdout). */
static double monotonic_seconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static void fail(const char* what, const char* detail) {
    fprintf(stderr, "%s %s failed: %s\n", what, detail ? detail : "", last_error ? last_error() : "");
    leave(2);
}

/* Start the preloaded Python before any FMU is loaded. Every pythonfmu FMU binary has its own
 * static interpreter guard that calls Py_Initialize when Python is not running yet and
 * Py_Finalize when that FMU's library is unloaded; with several FMUs instantiated from engine
 * threads, two guards can initialise at once, or the first FMU unloaded finalises Python under
 * the others ("corrupted double-linked list"). Started here, Python is "already running" for
 * every FMU, as in a Python host, and is never finalised. The GIL is released for the engine's
 * threads (the FMUs take it with PyGILState_Ensure). */
static void start_python(void) {
    int (*is_initialized)(void) = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void (*initialize)(int) = dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void* (*save_thread)(void) = dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (!is_initialized || !initialize || !save_thread) {
        fprintf(stderr, "libpython is not loaded: start the host with LD_PRELOAD=<libpython>\n");
        leave(4);
    }
    if (!is_initialized()) {
        initialize(0); /* 0: leave signal handling to the host */
        save_thread();
    }
}

static void open_library(const char* path, const char* error_function) {
    start_python();
    lib = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) { fprintf(stderr, "cannot load %s: %s\n", path, dlerror()); leave(3); }
    last_error = (const char* (*)(void))sym(error_function);
}

#endif
