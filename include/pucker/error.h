/* pucker error reporting: return codes and a caller-owned message buffer.
 * Every fallible library call takes a pk_err* (which may be NULL) and fills it on failure with
 * a code and a message naming the bad input; there is no global "last error". */
#ifndef PUCKER_ERROR_H
#define PUCKER_ERROR_H

#ifdef __cplusplus
extern "C" {
#endif

enum {
    PK_OK = 0,
    PK_EINVAL = -1,   /* an argument or input value is invalid */
    PK_ENOMEM = -2,   /* allocation failed */
    PK_ENUMERIC = -3, /* non-finite energy or gradient, or a numerical breakdown */
    PK_EIO = -4,      /* a file could not be read or written */
    PK_EFORMAT = -5,  /* a file exists but is not what pucker expects */
    PK_ELIB = -6,     /* an external library (NLopt, CHOLMOD, HDF5, LAPACK) failed */
};

typedef struct {
    int code;      /* PK_OK or one of the negative PK_E* codes */
    char msg[256]; /* human-readable description, NUL-terminated */
} pk_err;

/* Record an error: sets err->code and formats err->msg (printf-style). err may be NULL.
 * Returns code, so that `return pk_err_set(err, PK_EINVAL, "...", ...);` works. */
int pk_err_set(pk_err *err, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Reset err to PK_OK with an empty message. err may be NULL. */
void pk_err_clear(pk_err *err);

/* A short constant name for a code ("invalid argument", ...). Never NULL. */
const char *pk_err_name(int code);

#ifdef __cplusplus
}
#endif
#endif
