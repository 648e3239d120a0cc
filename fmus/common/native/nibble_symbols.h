/* Names and visibility of every symbol of a native FMU other than its fmi2* entry points, set in
 * the sources so that they hold whatever the build flags (FMI tools rebuild from sources/ with
 * their own). Included before any declaration of the runtime or a unit.
 *
 * - Shared library (FMI2_FUNCTION_PREFIX undefined): everything declared after this header is
 *   hidden (GCC and clang; a Windows DLL exports only what is __declspec(dllexport)), so the
 *   library exports the fmi2* functions that fmi2Functions.h declares FMI2_Export and nothing
 *   else, and cannot clash with the symbols of another FMU or of the host.
 * - Static link of several FMUs (FMI2_FUNCTION_PREFIX=<modelIdentifier>_, as the FMI standard
 *   prescribes for the entry points): every external name of the runtime and of the unit gets
 *   the same prefix, through nibble_names.h, which the build generates into each FMU's sources/
 *   from the names its objects define.
 *
 * The C library's headers are included first: a function declared under the hidden pragma is
 * taken to be defined in this library, and the link fails when it is the C library's. A source
 * that needs another standard header with functions includes it here.
 */
#ifndef NIBBLE_SYMBOLS_H
#define NIBBLE_SYMBOLS_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef FMI2_FUNCTION_PREFIX
#define NIBBLE_PASTE_(prefix, name) prefix##name
#define NIBBLE_PASTE(prefix, name) NIBBLE_PASTE_(prefix, name)
#define NIBBLE_PREFIXED(name) NIBBLE_PASTE(FMI2_FUNCTION_PREFIX, name)
#include "nibble_names.h"
#endif

/* NIBBLE_VISIBLE_INTERNALS keeps the internal functions visible: for tests that call a unit's
 * generated equations one by one from a shared library. */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__) && !defined(NIBBLE_VISIBLE_INTERNALS)
#pragma GCC visibility push(hidden)
#endif

#endif /* NIBBLE_SYMBOLS_H */
