#!/bin/sh
# Mutation testing of pucker (make mutate; docs/testing.md). Each mutant in the list file is one
# exact snippet of one source file and its replacement. For each one the script checks that the
# snippet occurs exactly once (otherwise the mutant is "stale": the code it was written for has
# changed), applies it in a scratch copy of the tree (build-mutate/tree; the working tree is never
# touched), rebuilds, and runs the test executables one after another, stopping at the first that
# fails. A mutant some test fails on is killed; one all tests pass on survived.
#
#   scripts/mutate.sh [-f LIST] [-t SECONDS] [-n] [-B] [ID ...]
#     -f LIST      mutant list (default tests/mutants.txt)
#     -t SECONDS   time limit per test executable (default 300; a test that runs out kills)
#     -n           only check the list: print stale mutants, build and run nothing
#     -B           run the baseline (unmutated tree, every test) even if it passed on these sources
#     ID ...       run only these mutants, in this order (default: all, in the list's order)
#
# List format (tests/mutants.txt): blocks separated by blank lines, '#' lines are comments.
#   id: short-name
#   file: src/part/module.c
#   tests: test_a test_b (optional: the test executables most likely to kill it, run first)
#   from: the exact original text (one line, may be part of a line)
#   to: its replacement
#   desc: what the mutation means
#   equivalent: why it cannot change any result (optional; such mutants are listed, not run)
# The closing summary counts killed / survived / equivalent / stale / not built and the score,
# killed / (killed + survived).
#
# Cost. Every mutant still runs against the whole suite, fail-fast, but in its own order: the
# executables named by its tests: line first, then test_pinned, then the others fastest first
# (their times are measured by the baseline run). A killed mutant stops at its first failing test,
# so only a survivor runs everything. Only what changed is built: the scratch copy and its build
# directory are kept between mutants and between runs (the copy is synchronised file by file, so
# unchanged files keep their times; a first run seeds it from ./build when that exists), the
# library is relinked after each mutation, and ./pucker and each test executable are linked just
# before a test needs them. The original object of the mutated file is kept aside and put back
# afterwards, so the next mutant does not recompile it. The baseline (each test on the unmutated
# tree) runs once per state of the sources that test depends on.
set -u
list=tests/mutants.txt
tlimit=300
check_only=0
force_baseline=0
while getopts f:t:nB opt; do
    case $opt in
    f) list=$OPTARG ;;
    t) tlimit=$OPTARG ;;
    n) check_only=1 ;;
    B) force_baseline=1 ;;
    *) echo "usage: scripts/mutate.sh [-f LIST] [-t SECONDS] [-n] [-B] [ID ...]" >&2; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
root=$(pwd)
[ -f "$list" ] || { echo "mutate: no mutant list $list" >&2; exit 2; }
list=$(cd "$(dirname "$list")" && pwd)/$(basename "$list")
scratch=$root/build-mutate
tree=$scratch/tree
log=$scratch/log
mkdir -p "$scratch"

# One run at a time: a second one would synchronise the copy under the first one's mutant. The
# lists a run reads as it goes (files, records) are its own, so that a check (-n) beside it
# cannot change them.
files_list=$scratch/files.$$
records_list=$scratch/records.$$
if [ "$check_only" = 0 ]; then
    mkdir "$scratch/running" 2>/dev/null || {
        echo "mutate: another run is using $scratch (if none is, remove $scratch/running)" >&2
        exit 2
    }
    trap 'rmdir "$scratch/running" 2>/dev/null; rm -f "$files_list" "$records_list"' EXIT
else
    trap 'rm -f "$files_list" "$records_list"' EXIT
fi
trap 'exit 130' INT TERM HUP

# -- the scratch copy: tracked and new (not ignored) files of the working tree --
# Synchronised file by file: a file is copied (with its time) only when it differs, so the kept
# build directory rebuilds only what changed since the last run (or what a killed run left
# mutated). Files no longer in the tree are removed from the copy.
git ls-files -z --cached --others --exclude-standard | tr '\0' '\n' | grep -v '^build-mutate/' \
    >"$files_list" || { echo "mutate: git ls-files failed" >&2; exit 1; }
if [ "$check_only" = 1 ]; then
    : # the list is checked against the working tree itself (below); the copy is not touched
else
    fresh=0
    [ -d "$tree" ] || fresh=1
    mkdir -p "$tree"
    if [ "$fresh" = 1 ]; then
        tr '\n' '\0' <"$files_list" | tar --null -T - -cf - | tar -xf - -C "$tree" ||
            { echo "mutate: cannot copy the tree into $tree" >&2; exit 1; }
        # seed the build directory from the working tree's: objects newer than their sources stay
        if [ -d build ]; then
            cp -a build "$tree/build" 2>/dev/null || rm -rf "$tree/build"
        fi
    else
        while IFS= read -r f; do
            [ -f "$f" ] || continue
            if ! cmp -s "$f" "$tree/$f"; then
                mkdir -p "$tree/$(dirname "$f")" && cp -p "$f" "$tree/$f" && touch "$tree/$f"
            fi
        done <"$files_list"
        (cd "$tree" && find src include tests scripts -type f 2>/dev/null) | sort >"$scratch/copied"
        sort "$files_list" | comm -23 "$scratch/copied" - | while IFS= read -r f; do rm -f "$tree/$f"; done
    fi
    cd "$tree" || exit 1
fi

all_tests() { ls tests/test_*.c | sed 's|^tests/\(.*\)\.c$|\1|'; }

# Test executables in the order for a mutant whose preferred tests are $1: those first, then
# test_pinned (fast and aimed at the physics), then the others by their baseline time.
tests_in_order() {
    {
        for t in $1; do echo "$t"; done
        echo test_pinned
        if [ -f "$scratch/times" ]; then
            sort -n "$scratch/times" | awk '{ print $2 }'
        fi
        all_tests
    } | awk -v known="$(all_tests | tr '\n' ' ')" '
        BEGIN { n = split(known, k, " "); for (i = 1; i <= n; i++) ok[k[i]] = 1 }
        ok[$0] && !seen[$0]++'
}

# The library (./pucker and the test executables are linked as they are needed).
build() {
    make -j1 --no-print-directory build/libpucker.a >"$log" 2>&1
}

# Does test $1 run the CLI? Then ./pucker is linked before it runs.
uses_cli() { grep -q -E 'tu_run_cli|PUCKER|mpirun' "tests/$1.c"; }

# Run the tests until the first failure; print the name of the failing one (nothing if all pass).
# With $2 = baseline, record each test's seconds in $scratch/times and its stamp as passed.
run_tests() {
    for t in $(tests_in_order "$1"); do
        if [ "${2:-}" = baseline ] && grep -q -x "$t $(test_stamp "$t")" "$scratch/baseline-ok" 2>/dev/null; then
            continue
        fi
        if ! { ! uses_cli "$t" || make -j1 --no-print-directory pucker >>"$log" 2>&1; } ||
            ! make -j1 --no-print-directory "build/tests/$t" >>"$log" 2>&1; then
            echo "$t (does not build)"
            return
        fi
        t0=$(date +%s)
        if ! PUCKER=./pucker timeout "$tlimit" "build/tests/$t" </dev/null >"$log.test" 2>&1; then
            echo "$t"
            return
        fi
        if [ "${2:-}" = baseline ]; then
            { grep -v " $t$" "$scratch/times" 2>/dev/null; echo "$(($(date +%s) - t0)) $t"; } >"$scratch/times.new"
            mv "$scratch/times.new" "$scratch/times"
            echo "$t $(test_stamp "$t")" >>"$scratch/baseline-ok"
        fi
    done
    : # every test passed
}

# The baseline (every test on the unmutated tree) is kept per test: its stamp is a checksum of
# the sources every test depends on (the library, the CLI, the test helpers, the Makefile: all
# copied files but the test sources, the documents, the mutant list and this script) and of the
# test's own source. A test is run again when its stamp changes.
lib_stamp=$(sort "$files_list" |
    grep -v -E '^docs/|\.md$|^tests/mutants\.txt$|^scripts/mutate\.sh$|^tests/test_[^/]*\.c$' |
    while IFS= read -r f; do [ -f "$f" ] && echo "$f"; done |
    tr '\n' '\0' | xargs -0 cat | cksum | awk '{ print $1 "-" $2 }')
test_stamp() { echo "$lib_stamp-$(cksum <"tests/$1.c" | awk '{ print $1 "-" $2 }')"; }

if [ "$check_only" = 0 ]; then
    echo "mutate: build in $tree" >&2
    if ! build; then
        echo "mutate: the unmutated tree does not build (see $log)" >&2
        exit 1
    fi
    [ "$force_baseline" = 1 ] && rm -f "$scratch/baseline-ok"
    # keep only the stamps of the current sources
    if [ -f "$scratch/baseline-ok" ]; then
        for t in $(all_tests); do grep -x "$t $(test_stamp "$t")" "$scratch/baseline-ok"; done \
            >"$scratch/baseline-ok.new"
        mv "$scratch/baseline-ok.new" "$scratch/baseline-ok"
    fi
    echo "mutate: baseline: the tests not yet passed on these sources (-B: all of them)" >&2
    first=$(run_tests "" baseline)
    if [ -n "$first" ]; then
        echo "mutate: the unmutated tree fails $first; fix the tests first (see $log.test)" >&2
        exit 1
    fi
fi

# -- the mutants, one record per line: id, file, from, to, desc, equivalent, tests, separated by
# the unit separator (a tab would do, but read collapses consecutive tabs: empty fields vanish)
records=$(awk '
    function flush() { us = "\037"
                       if (id != "") print id us file us from us to us desc us eq us tests;
                       id = file = from = to = desc = eq = tests = "" }
    /^#/ { next }
    /^[ \t]*$/ { flush(); next }
    { key = $0; sub(/:.*/, "", key); val = $0; sub(/^[^:]*: ?/, "", val)
      if (key == "id") id = val; else if (key == "file") file = val; else if (key == "from") from = val
      else if (key == "to") to = val; else if (key == "desc") desc = val
      else if (key == "equivalent") eq = val; else if (key == "tests") tests = val
      else { print "mutate: unknown key " key " in line " NR > "/dev/stderr" } }
    END { flush() }' "$list")

want() { # is mutant $1 selected?
    [ -z "$selected" ] && return 0
    for s in $selected; do [ "$s" = "$1" ] && return 0; done
    return 1
}
selected="$*"
killed=0 survived=0 equivalent=0 stale=0 unbuilt=0
survivors="" stales=""
us=$(printf '\037')
# in the order of the IDs given (all: the list's order)
if [ -n "$selected" ]; then
    for s in $selected; do
        printf "%s\n" "$records" | awk -F "$(printf '\037')" -v id="$s" '$1 == id'
    done >"$records_list"
else
    printf "%s\n" "$records" >"$records_list"
fi
# (the records come in on descriptor 3 and the tests read /dev/null: mpirun, which
# test_distributed runs, reads its standard input, and once ended a run by eating the list)
while IFS="$us" read -r id file from to desc eq tests <&3; do
    [ -n "$id" ] || continue
    want "$id" || continue
    if [ -n "$eq" ]; then
        equivalent=$((equivalent + 1))
        echo "EQUIVALENT $id ($file): $desc -- $eq"
        continue
    fi
    if [ ! -f "$file" ]; then
        stale=$((stale + 1)); stales="$stales $id"
        echo "STALE      $id: $file does not exist"
        continue
    fi
    n=$(FROM=$from awk '{ s = s $0 "\n" } END { n = 0
            while ((i = index(s, ENVIRON["FROM"])) > 0) { n++; s = substr(s, i + 1) } print n }' "$file")
    if [ "$n" != 1 ]; then
        stale=$((stale + 1)); stales="$stales $id"
        echo "STALE      $id: the snippet occurs $n times in $file"
        continue
    fi
    for t in $tests; do
        [ -f "tests/$t.c" ] || echo "mutate: $id names $t, which is not a test executable" >&2
    done
    if [ "$check_only" = 1 ]; then
        echo "OK         $id ($file)"
        continue
    fi
    t0=$(date +%s)
    obj=build/${file%.c}.o
    cp -p "$file" "$scratch/original"
    keep_obj=0
    case $file in *.c) [ -f "$obj" ] && cp -p "$obj" "$scratch/original.o" && keep_obj=1 ;; esac
    FROM=$from TO=$to awk '{ s = s $0 "\n" } END { i = index(s, ENVIRON["FROM"])
            printf "%s%s%s", substr(s, 1, i - 1), ENVIRON["TO"],
                   substr(s, i + length(ENVIRON["FROM"])) }' "$scratch/original" >"$file"
    if ! build; then
        unbuilt=$((unbuilt + 1))
        echo "NOT BUILT  $id ($file): the mutant does not compile (see the mutant list)"
        tail -n 5 "$log" | sed 's/^/    /'
    else
        first=$(run_tests "$tests")
        secs=$(($(date +%s) - t0))
        if [ -n "$first" ]; then
            killed=$((killed + 1))
            echo "KILLED     $id ($file) by $first [${secs} s]: $desc"
        else
            survived=$((survived + 1)); survivors="$survivors $id"
            echo "SURVIVED   $id ($file) [${secs} s]: $desc"
        fi
    fi
    # Put the original back. With its object kept aside, the source gets its old time and the
    # object a new one (the library is relinked, nothing recompiled); otherwise the source gets a
    # new time and the next build recompiles it.
    if [ "$keep_obj" = 1 ]; then
        cp -p "$scratch/original" "$file"
        cp -p "$scratch/original.o" "$obj" && touch "$obj"
    else
        cp "$scratch/original" "$file"
    fi
done 3<"$records_list"

total=$((killed + survived))
score=$(awk -v k=$killed -v t=$total 'BEGIN { if (t) printf "%.1f %%", 100 * k / t; else print "n/a" }')
echo "mutate: $killed killed, $survived survived, $equivalent equivalent, $stale stale, $unbuilt not built; score $score (killed / (killed + survived))"
[ -n "$survivors" ] && echo "mutate: survived:$survivors"
[ -n "$stales" ] && echo "mutate: stale (update tests/mutants.txt):$stales"
[ "$survived" -eq 0 ] && [ "$stale" -eq 0 ]
