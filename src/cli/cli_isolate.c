/* Reading a catalog once in a child process before the CLI reads it itself. HDF5 1.10.8 can read
 * out of bounds on files whose internal HDF5 structures are damaged, before pucker sees any data
 * (docs/robustness.md); if that kills the child, the command refuses the file instead of
 * crashing. The library never forks: this is the CLI's own choice, made here. Sanitizer and fuzz
 * builds (and -DPUCKER_NO_ISOLATION) read directly, so that every defect is seen where it is. */
#include "cli.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__SANITIZE_ADDRESS__) || defined(PUCKER_NO_ISOLATION)
#define CLI_ISOLATE 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define CLI_ISOLATE 0
#endif
#endif
#ifndef CLI_ISOLATE
#define CLI_ISOLATE 1
#endif

int cli_catalog_probe(const char *cmd, const char *path)
{
    struct stat st;
    if (!CLI_ISOLATE || !path || stat(path, &st) != 0 || !S_ISREG(st.st_mode))
        return CLI_OK; /* nothing to probe: the direct read reports it */
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0)
        return CLI_OK; /* no child: read directly */
    if (pid == 0) {
        pk_err err;
        pk_catalog *c = pk_catalog_open_read(path, &err);
        pk_catalog_destroy(c);
        _exit(0); /* a refusal is fine here: only a crash matters */
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            return CLI_OK;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
        return CLI_OK;
    cli_error(cmd, "'%s': HDF5 failed reading it (its internal HDF5 structures are damaged)", path);
    return CLI_USAGE;
}
