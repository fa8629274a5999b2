# Helpers for the shell tests (tests/test_*.sh, run by scripts/run-tests.sh among the cmocka
# executables): each check is one test case, and the closing lines use cmocka's summary format
# so that the counts add up to make test's "tests: N passed, M failed".
#   . "$(dirname "$0")/shtest.sh"
#   check "what it asserts" COMMAND...     one test case: passes when COMMAND exits 0
#   skip "why"                             says why a group of checks did not run
#   finish                                 prints the summary, exits 1 if any check failed
sh_passed=0
sh_failed=0
sh_log=""

check() {
    what=$1
    shift
    [ -n "$sh_log" ] || sh_log=$(mktemp)
    if "$@" >"$sh_log" 2>&1; then
        sh_passed=$((sh_passed + 1))
        echo "[       OK ] $what"
    else
        sh_failed=$((sh_failed + 1))
        echo "[  ERROR   ] $what"
        sed 's/^/    | /' "$sh_log" | tail -n 30
    fi
}

skip() {
    echo "[  SKIPPED ] $1"
}

finish() {
    [ -z "$sh_log" ] || rm -f "$sh_log"
    echo "[  PASSED  ] $sh_passed test(s)."
    if [ "$sh_failed" -gt 0 ]; then
        echo "[  FAILED  ] $sh_failed test(s)."
        exit 1
    fi
    exit 0
}

# field NAME FILE: the value after "NAME " on the first line that has it ("energy 0.5 ...")
field() {
    awk -v k="$1" '{ for (i = 1; i < NF; i++) if ($i == k) { print $(i + 1); exit } }' "$2"
}

# close A B RTOL ATOL: |A - B| <= ATOL + RTOL |B| (fails on non-numbers)
close() {
    awk -v a="$1" -v b="$2" -v r="$3" -v t="$4" 'BEGIN {
        if (a == "" || b == "" || a + 0 != a || b + 0 != b) { print "not numbers: " a ", " b; exit 1 }
        d = a - b; if (d < 0) d = -d; m = b < 0 ? -b : b
        if (d <= t + r * m) exit 0
        printf "%s vs %s: |diff| %g > %g\n", a, b, d, t + r * m; exit 1 }'
}
