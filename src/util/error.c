/* pucker error reporting: see include/pucker/error.h. */
#include "pucker/error.h"

#include <stdarg.h>
#include <stdio.h>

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

const char *pk_err_name(int code)
{
    switch (code) {
    case PK_OK:
        return "ok";
    case PK_EINVAL:
        return "invalid argument";
    case PK_ENOMEM:
        return "out of memory";
    case PK_ENUMERIC:
        return "numerical failure";
    case PK_EIO:
        return "input/output error";
    case PK_EFORMAT:
        return "bad file format";
    case PK_ELIB:
        return "library failure";
    default:
        return "unknown error";
    }
}
