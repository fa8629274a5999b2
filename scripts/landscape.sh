#!/bin/sh
# The metastability atlas (docs/landscape.md "The metastability atlas"), run by make landscape:
# copies the committed candidate catalogs (catalog/*_cand.h5: the named J1-J3 states of each
# array, each in its own period cell) to a scratch directory (catalog/ is never written), connects
# all their minima by single flips, and writes per catalog the escape table at T, the annealing
# outcome and the disconnectivity graph (docs/figures/network_<name>.svg), then the Langevin check
# of the rates (tests/test_kinetics with PK_LANGEVIN_FULL=1). Tables go to $OUT/atlas.md.
#   sh scripts/landscape.sh [--enum] [--no-scan] [--no-langevin] [OUT]
#   --enum         also connect the enumeration catalogs (*_enum.h5, up to 8 impurities per cell;
#                  hours of CPU)
#   --no-scan      skip the candidate states of tri (2,2) and square (0,2) at more gamma values
#                  (relaxed here by pucker candidates into the scratch directory)
# Runs under nice -n 10. Environment: PUCKER (default ./pucker), T (default 0.002), ANNEAL
# (default 0.01,0.0005,1e-6), BUILD (default build), CATALOGS (the committed catalogs to connect,
# default all of the kinds chosen), SCAN_SPECS ("lattice n,m gamma ...;...", default
# "tri 2,2 20 30 60 80;square 0,2 22 35 70 80").
set -eu
PUCKER=${PUCKER:-./pucker}
T=${T:-0.002}
ANNEAL=${ANNEAL:-0.01,0.0005,1e-6}
BUILD=${BUILD:-build}
kinds="cand"
langevin=1
scan=1
out=""
for a in "$@"; do
    case "$a" in
    --enum) kinds="cand enum" ;;
    --no-langevin) langevin=0 ;;
    --no-scan) scan=0 ;;
    *) out="$a" ;;
    esac
done
out=${out:-$BUILD/landscape}
mkdir -p "$out" docs/figures
md="$out/atlas.md"
: > "$md"
# process CAT NAME GAMMA: connect, kinetics, figure, table rows (the catalog is a scratch copy)
process() {
    catf=$1
    name=$2
    gamma=$3
    start=$(date +%s)
    nice -n 10 "$PUCKER" connect "$catf" --quiet > "$out/$name.connect.txt" 2>&1
    nice -n 10 "$PUCKER" kinetics "$catf" --T "$T" --anneal "$ANNEAL" > "$out/$name.kinetics.txt"
    # the PATHSAMPLE files need ln prod for every minimum (not for flat ones, never searched from)
    nice -n 10 "$PUCKER" kinetics "$catf" --T "$T" --export-pathsample "$out/$name.export" \
        > /dev/null 2>&1 || echo "landscape: $name: no PATHSAMPLE export (a minimum without ln prod)"
    nice -n 10 "$PUCKER" landscape "$catf" --out "docs/figures/network_$name.svg" --levels 16 \
        --label 8 > /dev/null
    secs=$(($(date +%s) - start))
    best=$(sed -n 's/^most occupied at T1: minimum \([0-9]*\).*/\1/p' "$out/$name.kinetics.txt")
    # state names: catalog id -> key (pucker catalog list), key -> name (pucker patterns)
    base=${name#scan_}
    lat=$(echo "$base" | cut -d_ -f1)
    arr=$(echo "$base" | cut -d_ -f2,3 | tr _ ,)
    "$PUCKER" catalog list "$catf" | awk 'NF == 8 && $1 ~ /^[0-9]+$/ { print $1, $3, $(NF - 1), $NF }' > "$out/$name.keys"
    "$PUCKER" patterns --lattice "$lat" --array "$arr" |
        awk '$NF ~ /^[0-9]+:[0-9]+,[0-9]+,[0-9]+:/ && NF >= 8 { print $NF, $1 }' > "$out/$name.names"
    {
        echo "### $name"
        echo
        sed -n '1p' "$out/$name.connect.txt"
        echo "(wall ${secs} s). Escapes at T = $T (k a0^2/k_B); anneal $ANNEAL (T0,T1,rate): most occupied minimum $best."
        echo
        echo "| minimum | state | pattern | N | E/N | saddles out | lowest barrier | escape time | annealed | Boltzmann T1 |"
        echo "|---|---|---|---|---|---|---|---|---|---|"
        awk -v keys="$out/$name.keys" -v names="$out/$name.names" '
            /^ minimum  saddles/ { esc = 1; next }
            esc && NF == 5 && $1 ~ /^[0-9]+$/ { ns[$1] = $2; lb[$1] = $3; et[$1] = $5; n = $1 + 1 }
            /^anneal / { esc = 0 }
            /^ minimum       occupation/ { occ = 1; next }
            occ && NF == 3 { o[$1] = $2; b[$1] = $3 }
            /^most occupied/ { occ = 0 }
            END {
                while ((getline line < names) > 0) { split(line, f, " "); nm[f[1]] = f[2] }
                while ((getline line < keys) > 0) {
                    split(line, f, " ")
                    id = f[1]
                    st = (f[4] in nm) ? nm[f[4]] : "-"
                    split(f[4], kk, ":")
                    printf "| %s | %s | `%s` | %s | %.10g | %s | %s | %s | %.4g | %s |\n",
                        id, st, f[3], kk[1], f[2], ns[id], lb[id], et[id], o[id], b[id]
                }
            }' "$out/$name.kinetics.txt"
        echo
    } > "$md.part"
    awk -v g="$gamma" -v lat="$lat" -v arr="$arr" -F'|' '/^\| [0-9]+ \|/ {
        gsub(/ /, "", $3); gsub(/ /, "", $5); gsub(/ /, "", $8)
        print lat, arr, g, $3, $5, $8 }' "$md.part" >> "$out/barriers.txt"
    cat "$md.part" >> "$md"
    echo "landscape: $name done (${secs} s)"
}

: > "$out/barriers.txt"
if [ -z "${CATALOGS:-}" ]; then
    CATALOGS=""
    for kind in $kinds; do
        CATALOGS="$CATALOGS $(echo catalog/*_"$kind".h5)"
    done
fi
for src in $CATALOGS; do
    name=$(basename "$src" .h5)
    cp "$src" "$out/$name.h5"
    gamma=$(echo "$name" | sed 's/.*_g\([0-9.]*\)_.*/\1/')
    process "$out/$name.h5" "$name" "$gamma"
done
# barriers against gamma on the smallest cells: the candidate states at more gamma values
if [ "$scan" = 1 ]; then
    specs=${SCAN_SPECS:-"tri 2,2 20 30 60 80;square 0,2 22 35 70 80"}
    old_ifs=$IFS
    IFS=';'
    set -- $specs
    IFS=$old_ifs
    for spec in "$@"; do
        set -- $spec
        lat=$1
        arr=$2
        shift 2
        for g in "$@"; do
            name="scan_${lat}_$(echo "$arr" | tr , _)_g${g}_cand"
            rm -f "$out/$name.h5"
            nice -n 10 "$PUCKER" candidates --lattice "$lat" --array "$arr" --gamma "$g" --own-cells \
                --catalog "$out/$name.h5" --quiet > "$out/$name.candidates.txt" 2>&1
            process "$out/$name.h5" "$name" "$g"
        done
    done
fi
# the table of lowest single-flip barriers (per cell, k a0^2) of each named state against gamma
{
    echo "### Lowest single-flip barrier out of each named state (per cell, k a0^2)"
    echo
    echo "| lattice | array | state | N | gamma: barrier |"
    echo "|---|---|---|---|---|"
    sort -k1,1 -k2,2 -k4,4 -k3,3n "$out/barriers.txt" | awk '$4 != "-" {
        k = $1 " " $2 " " $4 " " $5
        if (k != last) { if (last != "") print row " |"; row = "| " $1 " | " $2 " | " $4 " | " $5 " | "; last = k }
        row = row sprintf("%s: %s; ", $3, $6) }
        END { if (last != "") print row " |" }'
    echo
} >> "$md"
if [ "$langevin" = 1 ]; then
    echo "landscape: Langevin check (several minutes)"
    PK_LANGEVIN_FULL=1 PUCKER="$PUCKER" nice -n 10 "$BUILD/tests/test_kinetics" > "$out/langevin.txt" 2>&1
    grep ' T 0' "$out/langevin.txt" >> "$md" || true
fi
echo "landscape: tables in $md"
