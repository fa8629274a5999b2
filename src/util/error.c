/* pucker error reporting: see include/pucker/error.h. */
#include "pucker/error.h"

#include <stdarg.h>
#include <stdio.h>

#include "util/util_internal.h"

int pk_err_set(pk_err *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->code = code;
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return code;
}

void pk_err_clear(pk_err *err)
{
    if (err) {
        err->code = PK_OK;
        err->msg[0] = '\0';
    }
}

/* by -code: PK_OK, PK_EINVAL, ..., PK_ELIB */
static const char *const err_names[] = {"ok",
                                        "invalid argument",
                                        "out of memory",
                                        "numerical failure",
                                        "input/output error",
                                        "bad file format",
                                        "library failure"};

const char *pk_err_name(int code)
{
    const char *s = pk_name_of(err_names, PK_N_NAMES(err_names), -(long)code);
    return s ? s : "unknown error";
}
