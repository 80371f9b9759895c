/* The master's logger: FMI 2.0 declares it variadic, which Rust cannot define, so it lives here and
 * hands the formatted text to Rust. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

void fmi2_host_record(void *environment, const char *instance, int status, const char *category,
                      const char *text);

void fmi2_host_logger(void *environment, const char *instance, int status, const char *category,
                      const char *message, ...) {
    va_list args;
    va_start(args, message);
    va_list copy;
    va_copy(copy, args);
    int length = vsnprintf(NULL, 0, message ? message : "", copy);
    va_end(copy);
    char stack[512];
    char *text = stack;
    if (length >= (int)sizeof stack) {
        text = malloc((size_t)length + 1);
    }
    if (text && length >= 0) {
        vsnprintf(text, (size_t)length + 1, message ? message : "", args);
        fmi2_host_record(environment, instance, status, category, text);
    }
    if (text != stack) {
        free(text);
    }
    va_end(args);
}
