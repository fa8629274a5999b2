#!/bin/sh
# The programs in examples/ (built by make test into $PK_BUILD/examples/) run and print what
# the library computes: each output is checked against a fact that does not come from the
# example itself (the CLI's own result, a flat state below threshold, a file round trip).
cd "$(dirname "$0")/.." || exit 1
. tests/shtest.sh
B=${PK_BUILD:-build}/examples
P=${PUCKER:-./pucker}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# relax_single at R = 12, gamma = 30 against `pucker relax` on the same model and tolerance:
# both relax with FIRE from the same start, so they agree to the tolerance's effect on E
# (|grad| < 1e-10 on ~10^3 coordinates: |dE| ~ 1e-16 relative; 1e-10 leaves room for
# round-off and is far below the 1e-2 an example on other parameters would show).
check "relax_single: converges and prints energy and height" \
    sh -c "$B/relax_single 12 30 > $T/single.txt && grep -q 'stop converged' $T/single.txt"
check "relax_single: energy equals pucker relax --hex 12 --gamma 30 --tol 1e-10 --method fire" sh -c "
    $P relax --hex 12 --gamma 30 --tol 1e-10 --method fire --json > $T/relax.json &&
    e=\$(python3 -c 'import json, sys; print(repr(json.load(sys.stdin)[\"energy\"]))' < $T/relax.json) &&
    . tests/shtest.sh && close \$(field energy $T/single.txt) \"\$e\" 1e-10 1e-14"
# gamma = 5 is far below the single impurity's threshold (gamma_c = 14.129 at R = 12, from
# the flat state's Hessian: pucker threshold --hex 12): the relaxed sheet is flat, so the
# height is zero to the gradient tolerance (|h| <~ max_grad / stiffness; 1e-6 is generous).
check "relax_single: below threshold (gamma 5) the impurity stays flat" sh -c "
    $B/relax_single 12 5 > $T/flat.txt && . tests/shtest.sh &&
    close \$(field height $T/flat.txt) 0 0 1e-6"
# the state file round trip: the stored energy is the relaxed one, the coordinates read back
# give it again (same doubles, same kernel: equal to the last bits; 1e-13 relative for safety)
check "zigzag_state: saves, loads and re-evaluates the same energy" sh -c "
    $B/zigzag_state $T/zz.h5 > $T/zz.txt && . tests/shtest.sh &&
    close \$(field energy $T/zz.txt) \$(field again $T/zz.txt) 1e-13 0"
check "zigzag_state: the file is a state file for pucker render" \
    "$P" render "$T/zz.h5" --out "$T/zz.svg"
# list_minima on a catalog of the candidates of a (2,2) array: as many rows as the catalog has
# minima (pucker catalog list), each with stored, buckled coordinates (max |z| > 0.1 a0 at
# gamma 40, far above threshold)
check "list_minima: one row per minimum of a candidates catalog, all buckled" sh -c "
    $P candidates --array 2,2 --hex 4 --gamma 40 --catalog $T/c.h5 --quiet > /dev/null 2>&1 &&
    $B/list_minima $T/c.h5 > $T/min.txt &&
    n=\$(sed -n 's/.*records, \([0-9]*\) minima.*/\1/p' $T/min.txt) &&
    rows=\$(grep -c '^[0-9]' $T/min.txt) &&
    want=\$($P catalog list $T/c.h5 | grep -c '^ \+[0-9]') &&
    echo \"header \$n rows \$rows catalog list \$want\" && [ \"\$n\" -gt 0 ] &&
    [ \"\$rows\" -eq \"\$n\" ] && [ \"\$want\" -eq \"\$n\" ] &&
    awk -F, 'NR > 2 && !(\$5 > 0.1) { exit 1 }' $T/min.txt"
finish
