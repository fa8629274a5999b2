#!/bin/sh
# Mutation testing of pucker (make mutate; docs/testing.md). Each mutant in the list file is one
# exact snippet of one source file and its replacement. For each one the script checks that the
# snippet occurs exactly once (otherwise the mutant is "stale": the code it was written for has
# changed), applies it in a scratch copy of the tree (build-mutate/tree; the working tree is never
# touched), rebuilds, and runs the test executables one after another, stopping at the first that
# fails. A mutant some test fails on is killed; one all tests pass on survived.
#
#   scripts/mutate.sh [-f LIST] [-t SECONDS] [ID ...]
#     -f LIST      mutant list (default tests/mutants.txt)
#     -t SECONDS   time limit per test executable (default 300; a test that runs out kills)
#     -n           only check the list: print stale mutants, build and run nothing
#     ID ...       run only these mutants (default: all)
#
# List format (tests/mutants.txt): blocks separated by blank lines, '#' lines are comments.
#   id: short-name
#   file: src/part/module.c
#   from: the exact original text (one line, may be part of a line)
#   to: its replacement
#   desc: what the mutation means
#   equivalent: why it cannot change any result (optional; such mutants are listed, not run)
# The closing summary counts killed / survived / equivalent / stale / not built and the score,
# killed / (killed + survived).
set -u
list=tests/mutants.txt
tlimit=300
check_only=0
while getopts f:t:n opt; do
    case $opt in
    f) list=$OPTARG ;;
    t) tlimit=$OPTARG ;;
    n) check_only=1 ;;
    *) echo "usage: scripts/mutate.sh [-f LIST] [-t SECONDS] [-n] [ID ...]" >&2; exit 2 ;;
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

# -- the scratch copy: tracked and new (not ignored) files of the working tree --
rm -rf "$tree"
mkdir -p "$tree"
git ls-files -z --cached --others --exclude-standard | tar --null -T - -cf - | tar -xf - -C "$tree" ||
    { echo "mutate: cannot copy the tree into $tree" >&2; exit 1; }
cd "$tree" || exit 1

# Test executables, the physics pins first (they are fast and aimed at these mutations).
tests_in_order() {
    ls build/tests/test_* 2>/dev/null | grep -v '\.[od]$' | awk '
        /test_pinned$/ { print; next } { rest = rest $0 "\n" } END { printf "%s", rest }'
}

build() {
    make -j1 --no-print-directory all >"$log" 2>&1 &&
        make -j1 --no-print-directory $(ls tests/test_*.c | sed 's|^tests/\(.*\)\.c$|build/tests/\1|') \
            >>"$log" 2>&1
}

# Run the tests until the first failure; print the name of the failing one (nothing if all pass).
run_tests() {
    for t in $(tests_in_order); do
        if ! PUCKER=./pucker timeout "$tlimit" "$t" >"$log.test" 2>&1; then
            basename "$t"
            return
        fi
    done
}

if [ "$check_only" = 1 ]; then
    :
elif ! { echo "mutate: baseline build and tests in $tree" >&2; build; }; then
    echo "mutate: the unmutated tree does not build (see $log)" >&2
    exit 1
fi
[ "$check_only" = 1 ] || first=$(run_tests)
if [ "$check_only" = 0 ] && [ -n "$first" ]; then
    echo "mutate: the unmutated tree fails $first; fix the tests first" >&2
    exit 1
fi

# -- the mutants, one record per line: id, file, from, to, desc, equivalent (tab-separated) --
records=$(awk '
    function flush() { if (id != "") print id "\t" file "\t" from "\t" to "\t" desc "\t" eq;
                       id = file = from = to = desc = eq = "" }
    /^#/ { next }
    /^[ \t]*$/ { flush(); next }
    { key = $0; sub(/:.*/, "", key); val = $0; sub(/^[^:]*: ?/, "", val)
      if (key == "id") id = val; else if (key == "file") file = val; else if (key == "from") from = val
      else if (key == "to") to = val; else if (key == "desc") desc = val
      else if (key == "equivalent") eq = val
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
tab=$(printf '\t')
printf "%s\n" "$records" >"$scratch/records"
while IFS="$tab" read -r id file from to desc eq; do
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
    if [ "$check_only" = 1 ]; then
        echo "OK         $id ($file)"
        continue
    fi
    cp -p "$file" "$scratch/original"
    FROM=$from TO=$to awk '{ s = s $0 "\n" } END { i = index(s, ENVIRON["FROM"])
            printf "%s%s%s", substr(s, 1, i - 1), ENVIRON["TO"],
                   substr(s, i + length(ENVIRON["FROM"])) }' "$scratch/original" >"$file"
    if ! build; then
        unbuilt=$((unbuilt + 1))
        echo "NOT BUILT  $id ($file): the mutant does not compile (see the mutant list)"
        tail -n 5 "$log" | sed 's/^/    /'
    else
        first=$(run_tests)
        if [ -n "$first" ]; then
            killed=$((killed + 1))
            echo "KILLED     $id ($file) by $first: $desc"
        else
            survived=$((survived + 1)); survivors="$survivors $id"
            echo "SURVIVED   $id ($file): $desc"
        fi
    fi
    cp "$scratch/original" "$file" # a new mtime: the next build recompiles the original
done <"$scratch/records"

total=$((killed + survived))
score=$(awk -v k=$killed -v t=$total 'BEGIN { if (t) printf "%.1f %%", 100 * k / t; else print "n/a" }')
echo "mutate: $killed killed, $survived survived, $equivalent equivalent, $stale stale, $unbuilt not built; score $score (killed / (killed + survived))"
[ -n "$survivors" ] && echo "mutate: survived:$survivors"
[ -n "$stales" ] && echo "mutate: stale (update tests/mutants.txt):$stales"
cd "$root" && rm -rf "$tree"
[ "$survived" -eq 0 ] && [ "$stale" -eq 0 ]
