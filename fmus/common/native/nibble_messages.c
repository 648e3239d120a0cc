/* Refusal messages in the words of the Python units (fmus/common/errors.py). */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L /* newlocale, uselocale (POSIX.1-2008) */
#endif
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(__APPLE__)
#include <xlocale.h>
#endif

#include "nibble_unit.h"

/* The host's locale is the process's (or its thread's): a German one writes decimal commas in
 * printf's %g and %e. Messages are formatted under a thread-local "C" numeric locale instead, so
 * that they read as the Python build's (whose formatting ignores the locale) in every host. */
int nibble_vformat(char *buffer, size_t size, const char *format, va_list args)
{
#if defined(_WIN32)
    _locale_t c_numeric = _create_locale(LC_NUMERIC, "C");
    int written = c_numeric ? _vsnprintf_l(buffer, size, format, c_numeric, args) : vsnprintf(buffer, size, format, args);
    if (c_numeric)
        _free_locale(c_numeric);
    if (size > 0)
        buffer[size - 1] = '\0'; /* _vsnprintf_l does not terminate a truncated string */
#else
    locale_t c_numeric = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    locale_t previous = c_numeric ? uselocale(c_numeric) : (locale_t)0;
    int written = vsnprintf(buffer, size, format, args);
    if (c_numeric) {
        uselocale(previous);
        freelocale(c_numeric);
    }
#endif
    return written;
}

int nibble_format(char *buffer, size_t size, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int written = nibble_vformat(buffer, size, format, args);
    va_end(args);
    return written;
}

NibbleStatus nibble_report(NibbleReport *r, NibbleStatus status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    nibble_vformat(r->text, sizeof r->text, format, args);
    va_end(args);
    return status;
}

NibbleStatus nibble_invalid_value(NibbleReport *r, const char *name, double value, const char *limit_format, ...)
{
    char shown[40], limit[256];
    va_list args;
    va_start(args, limit_format);
    nibble_vformat(limit, sizeof limit, limit_format, args);
    va_end(args);
    nibble_float_repr(value, shown, sizeof shown);
    nibble_format(r->text, sizeof r->text, "%.128s = %s is invalid: it must be %s", name, shown, limit);
    return NIBBLE_INVALID;
}

/* Python's float repr: the shortest digits that read back to the same double, in positional
 * notation for decimal exponents -4..15 and in scientific notation (e-05, e+16) otherwise. */
void nibble_float_repr(double value, char *buffer, size_t size)
{
    if (isnan(value)) {
        snprintf(buffer, size, "nan");
        return;
    }
    if (isinf(value)) {
        snprintf(buffer, size, value > 0 ? "inf" : "-inf");
        return;
    }
    char scientific[40];
    for (int precision = 0; precision < 17; ++precision) {
        snprintf(scientific, sizeof scientific, "%.*e", precision, value);
        if (strtod(scientific, NULL) == value)
            break;
    }
    /* scientific = [-]d[.ddd]e(+|-)XX: split into sign, digits and decimal exponent */
    const char *p = scientific;
    int negative = 0;
    if (*p == '-') {
        negative = 1;
        ++p;
    }
    char digits[24];
    size_t n_digits = 0;
    for (; *p && *p != 'e'; ++p) /* the digits, without the decimal point of whatever locale */
        if (*p >= '0' && *p <= '9' && n_digits + 1 < sizeof digits)
            digits[n_digits++] = *p;
    digits[n_digits] = '\0';
    const int exponent = atoi(p + 1);
    char out[64];
    size_t k = 0;
    if (negative)
        out[k++] = '-';
    if (exponent >= -4 && exponent < 16) {
        if (exponent < 0) {
            out[k++] = '0';
            out[k++] = '.';
            for (int z = 0; z < -exponent - 1; ++z)
                out[k++] = '0';
            for (size_t i = 0; i < n_digits; ++i)
                out[k++] = digits[i];
        } else {
            size_t integer_digits = (size_t)exponent + 1;
            for (size_t i = 0; i < integer_digits; ++i)
                out[k++] = i < n_digits ? digits[i] : '0';
            out[k++] = '.';
            if (n_digits > integer_digits)
                for (size_t i = integer_digits; i < n_digits; ++i)
                    out[k++] = digits[i];
            else
                out[k++] = '0';
        }
        out[k] = '\0';
    } else {
        out[k++] = digits[0];
        if (n_digits > 1) {
            out[k++] = '.';
            for (size_t i = 1; i < n_digits; ++i)
                out[k++] = digits[i];
        }
        snprintf(out + k, sizeof out - k, "e%c%02d", exponent < 0 ? '-' : '+', abs(exponent));
    }
    snprintf(buffer, size, "%s", out);
}
