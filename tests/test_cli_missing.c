/* A missing or unreadable input file, through every command that reads one: the convention of
 * docs/robustness.md is exit 2 (bad input, like a damaged or foreign file; 1 is for a run that
 * failed or an output that could not be written) and a message "pucker <command>: error: ..."
 * naming the file as the user gave it. Two kinds of bad input per command: a name that does not
 * exist, and a directory where a file is expected (the tests may run as root, for whom a mode-000
 * file is still readable, so a directory is the unreadable input every user meets). The expected
 * status and file name come from the command line of each row and the documented convention,
 * never from the program's output. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char out[1 << 16];
static char dir[256];

/* Every command that reads an input file, with '@' for that file and '#' for the scratch
 * directory (where outputs go). */
static const struct {
    const char *cmd;  /* the command's name, as in its error prefix */
    const char *args; /* its command line after "pucker" */
} commands[] = {
    {"catalog", "catalog list @"},
    {"catalog", "catalog show @ 0"},
    {"catalog", "catalog export @"},
    {"catalog", "catalog merge #/merged.h5 @"},
    {"export", "export @ --format xyz --out #/a.xyz"},
    {"fit", "fit @"},
    {"report", "report @"},
    {"hessian", "hessian --state @"},
    {"render", "render @ --out #/a.svg"},
    {"structure", "structure @"},
    {"profile", "profile @"},
    {"landscape", "landscape @ --out #/g.svg"},
    {"kinetics", "kinetics @ --T 0.1"},
    {"connect", "connect @"},
    {"saddle", "saddle --pattern @"},
    {"path", "path --from @ --to @"},
    {"search", "search --array 2,2 --hex 4 --train @"},
};

/* every command: a missing or unreadable input is bad input (docs/robustness.md) */
static int expected_status(const char *cmd)
{
    (void)cmd;
    return 2;
}

/* args with '@' replaced by path and '#' by the scratch directory */
static void expand(const char *args, const char *path, char *buf, size_t cap)
{
    size_t n = 0;
    for (const char *p = args; *p; p++) {
        const char *sub = *p == '@' ? path : *p == '#' ? dir : NULL;
        size_t len = sub ? strlen(sub) : 1;
        if (n + len >= cap)
            fail_msg("command line too long: %s", args);
        memcpy(buf + n, sub ? sub : p, len);
        n += len;
    }
    buf[n] = '\0';
}

/* Run every command on input `bad` (a name inside the scratch directory); count mismatches. */
static int run_all(const char *bad)
{
    char path[512], args[1400], prefix[64];
    snprintf(path, sizeof path, "%s/%s", dir, bad);
    int n_bad = 0;
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++) {
        expand(commands[i].args, path, args, sizeof args);
        int st = tu_run_cli(args, out, sizeof out);
        int want = expected_status(commands[i].cmd);
        snprintf(prefix, sizeof prefix, "pucker %s: error: ", commands[i].cmd);
        const char *msg = strstr(out, prefix);
        if (st != want || !msg || !strstr(msg, bad)) {
            print_error("pucker %s: exit %d (want %d), the error must name '%s':\n%s\n", args, st,
                        want, bad, out);
            n_bad++;
        }
    }
    return n_bad;
}

static int setup(void **state)
{
    (void)state;
    if (tu_tmpdir_create(dir, sizeof dir, "climissing") != 0)
        return -1;
    char path[300];
    snprintf(path, sizeof path, "%s/isdir.h5", dir);
    return mkdir(path, 0777);
}

static int teardown(void **state)
{
    (void)state;
    return tu_tmpdir_remove(dir);
}

static void test_missing_file(void **state)
{
    (void)state;
    int n = run_all("nosuch.h5");
    if (n)
        fail_msg("%d commands did not refuse a missing input as documented", n);
}

static void test_directory_as_file(void **state)
{
    (void)state;
    int n = run_all("isdir.h5");
    if (n)
        fail_msg("%d commands did not refuse a directory as input as documented", n);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_missing_file),
        cmocka_unit_test(test_directory_as_file),
    };
    return cmocka_run_group_tests_name("cli_missing", tests, setup, teardown);
}
