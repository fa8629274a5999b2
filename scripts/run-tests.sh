#!/bin/sh
# Run each cmocka test executable given as an argument, then print one closing line that counts
# the test cases of all of them: "tests: N passed, M failed".
#
# With SANITIZER_LOG_DIR set (make check-asan), every process the tests start -- the test
# executables, the CLI they run, children forked by either -- writes its AddressSanitizer and
# LSan reports to files in that directory (log_path) instead of stderr, where a test that
# tolerates a crashed child would hide them. Any such file fails the run, and its report is
# printed under the test that produced it. UBSan inside an ASan build ignores log_path (GCC 12)
# and always writes to stderr: a "runtime error:" line or a sanitizer banner in a test's output
# fails the run too (tests/testutil.c fails a test whose CLI output holds one).
passed=0
failed=0
status=0
log=$(mktemp)
if [ -n "${SANITIZER_LOG_DIR:-}" ]; then
    mkdir -p "$SANITIZER_LOG_DIR" || exit 1
    SANITIZER_LOG_DIR=$(cd "$SANITIZER_LOG_DIR" && pwd)
    rm -f "$SANITIZER_LOG_DIR"/asan.* "$SANITIZER_LOG_DIR"/ubsan.* "$SANITIZER_LOG_DIR"/seen-*
    ASAN_OPTIONS="log_path=$SANITIZER_LOG_DIR/asan:detect_leaks=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
    UBSAN_OPTIONS="log_path=$SANITIZER_LOG_DIR/ubsan:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
    export ASAN_OPTIONS UBSAN_OPTIONS
fi
n_reports=0
for t in "$@"; do
    echo "== $t"
    "$t" >"$log" 2>&1
    rc=$?
    cat "$log"
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
    passed=$((passed + ${p:-0}))
    failed=$((failed + ${f:-0}))
    if [ "$rc" -ne 0 ]; then
        status=1
        # a crash before cmocka's summary still counts as a failure
        [ -z "$f" ] && failed=$((failed + 1))
    fi
    if [ -n "${SANITIZER_LOG_DIR:-}" ]; then
        if grep -q -E '^[^ ]*:[0-9]+:[0-9]+: runtime error: |^==[0-9]+==ERROR: [A-Za-z]+Sanitizer' "$log"; then
            echo "sanitizer report in the output of $t:"
            grep -E 'runtime error: |Sanitizer' "$log" | head -n 5
            n_reports=$((n_reports + 1))
            status=1
            failed=$((failed + 1))
        fi
        reports=$(ls "$SANITIZER_LOG_DIR"/asan.* "$SANITIZER_LOG_DIR"/ubsan.* 2>/dev/null)
        if [ -n "$reports" ]; then
            for r in $reports; do
                echo "sanitizer report ($(basename "$r")) during $t:"
                cat "$r"
                mv "$r" "$SANITIZER_LOG_DIR/seen-$(basename "$t")-$(basename "$r")"
                n_reports=$((n_reports + 1))
            done
            status=1
            failed=$((failed + 1))
        fi
    fi
done
rm -f "$log"
echo "tests: $passed passed, $failed failed"
if [ "$n_reports" -gt 0 ]; then
    echo "sanitizers: $n_reports report(s), kept in $SANITIZER_LOG_DIR"
fi
exit $status
