#!/bin/sh
# The parts of pucker and the includes between them (docs/architecture.md).
#
# Reads the #include "..." lines of src/*/*.c, src/*/*.h and include/pucker/*.h, maps each file
# and each included header to its part (the folder under src/; a public header pucker/NAME.h
# belongs to the part whose folder holds NAME.c, or else the one that defines its functions, or
# util when it declares none), and
#   - fails (exit 1, one line per offending include) when a file includes a part above its own in
#     PARTS, when a module includes one it must not see (NOT_INCLUDES), when the CLI includes a
#     library-private header, or when a folder or a header cannot be placed;
#   - draws the part graph with graphviz dot into docs/figures/architecture.png (edge labels:
#     number of include lines; an edge that points up is red), unless --check is given.
#
# Usage: sh scripts/architecture.sh [--check] [-o FILE.png]   (from the top of the tree)

set -u

# Lowest first: a part may include itself and the parts before it. The CLI sits on top.
PARTS="util geometry theory mechanics stability analysis explorer landscape distributed cli"
# Inside a part, modules that must not see another (A>B: module A includes nothing of module B;
# a module is a file's name without .c, .h or _internal.h). Symmetry and lattice code knows no
# physical model.
NOT_INCLUDES="lattice>model lattice>supercell lattice>spins supercell>model supercell>spins"

out=docs/figures/architecture.png
draw=1
while [ $# -gt 0 ]; do
    case $1 in
    --check) draw=0 ;;
    -o) shift; out=${1:?-o needs a file name} ;;
    -h | --help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "architecture.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
    shift
done
[ -d src ] && [ -d include/pucker ] || { echo "architecture.sh: run it from the top of the pucker tree" >&2; exit 2; }

tmp=$(mktemp -d) || exit 2
trap 'rm -rf "$tmp"' EXIT INT TERM

# -- the rank of each part --
i=0
for p in $PARTS; do
    echo "$p $i"
    i=$((i + 1))
done >"$tmp/rank"

# -- the owner part of each public header --
for h in include/pucker/*.h; do
    name=$(basename "$h" .h)
    owner=""
    for c in src/*/"$name".c; do
        [ -f "$c" ] && owner=$(echo "$c" | cut -d/ -f2) && break
    done
    if [ -z "$owner" ]; then
        # the part that defines a function the header declares (a definition: the name followed by
        # "(" on a line that starts with a type and does not end in ';')
        for fn in $(grep -oE '\bpk_[a-z0-9_]+ *\(' "$h" | tr -d ' (' | sort -u); do
            c=$(grep -lE "^[a-z].*[ *]$fn\(.*[^;]\$" src/*/*.c 2>/dev/null | grep -v '^src/cli/' | head -n 1)
            [ -n "$c" ] && owner=$(echo "$c" | cut -d/ -f2) && break
        done
    fi
    if [ -z "$owner" ] && [ "$name" = pucker ]; then
        owner=cli # the umbrella header includes every module: for the CLI only
    fi
    if [ -z "$owner" ] && ! grep -qE '\bpk_[a-z0-9_]+ *\(' "$h"; then
        owner=util # declares no functions (macros only): a leaf
    fi
    echo "pucker/$name.h ${owner:-?}"
done >"$tmp/owner"

# -- every include line: source file, its part, the header, the header's part --
for f in src/*/*.c src/*/*.h include/pucker/*.h; do
    [ -f "$f" ] || continue
    case $f in
    include/*) part=$(awk -v h="pucker/$(basename "$f")" '$1 == h { print $2 }' "$tmp/owner") ;;
    *) part=$(echo "$f" | cut -d/ -f2) ;;
    esac
    sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$f" | while read -r inc; do
        case $inc in
        pucker/*) t=$(awk -v h="$inc" '$1 == h { print $2 }' "$tmp/owner"); kind=public ;;
        */*) t=${inc%%/*}; kind=private ;;
        *) t=$part; kind=local ;;
        esac
        echo "$f $part $inc ${t:-?} $kind"
    done
done >"$tmp/edges"

# -- the checks --
awk -v parts="$PARTS" -v rules="$NOT_INCLUDES" '
    function module(path) { sub(/.*\//, "", path); sub(/\.[ch]$/, "", path); sub(/_internal$/, "", path); return path }
    BEGIN { n_rules = split(rules, r, " "); for (i = 1; i <= n_rules; i++) not_inc[r[i]] = 1 }
    FNR == NR { rank[$1] = $2; next }
    {
        file = $1; part = $2; inc = $3; t = $4; kind = $5
        if ((module(file) ">" module(inc)) in not_inc)
            bad[file ": #include \"" inc "\": module " module(file) " must not include " module(inc) " (NOT_INCLUDES)"]
        if (!(part in rank)) { bad[file ": part \"" part "\" is not in the part list (PARTS in scripts/architecture.sh)"]; next }
        if (t == "?") { bad[file ": #include \"" inc "\": no part holds this header"]; next }
        if (!(t in rank)) { bad[file ": #include \"" inc "\": \"" t "\" is not a part"]; next }
        if (part == "cli" && kind == "private")
            bad[file ": #include \"" inc "\": the CLI uses public headers only"]
        else if (rank[t] > rank[part])
            bad[file ": #include \"" inc "\": " part " includes " t ", a part above it (" parts ")"]
    }
    END { n = 0; for (b in bad) { print "architecture: " b; n++ } exit n > 0 }
' "$tmp/rank" "$tmp/edges" | sort >"$tmp/bad"
status=0
if [ -s "$tmp/bad" ]; then
    cat "$tmp/bad" >&2
    echo "architecture: $(wc -l <"$tmp/bad") layering violation(s)" >&2
    status=1
else
    n_files=$(cut -d' ' -f1 "$tmp/edges" | sort -u | wc -l)
    echo "architecture: $n_files files, $(wc -l <"$tmp/edges") include lines, no part includes one above it"
fi

[ "$draw" -eq 1 ] || exit $status
command -v dot >/dev/null 2>&1 || { echo "architecture.sh: graphviz dot is needed to draw (apt-get install -y graphviz), or use --check" >&2; exit 1; }

# -- the picture: parts bottom-up, an edge per pair of parts with the number of include lines --
{
    echo 'digraph pucker {'
    echo '  rankdir=TB; node [shape=box, style="rounded,filled", fillcolor="#eef3fb", fontname="Helvetica"];'
    echo '  edge [color="#55667788", fontname="Helvetica", fontsize=9];'
    for p in $PARTS; do
        n=$(ls src/"$p"/*.c 2>/dev/null | wc -l)
        if [ "$n" -gt 0 ]; then
            [ "$n" -eq 1 ] && files=file || files=files
            echo "  \"$p\" [label=\"$p\\n$n $files\"];"
        else
            echo "  \"$p\" [label=\"$p\\n(reserved)\", style=\"rounded,dashed\"];"
        fi
    done
    # the parts in their order, top to bottom (invisible edges keep the layers apart)
    echo "$PARTS" | tr ' ' '\n' | awk 'NR > 1 { printf "  \"%s\" -> \"%s\" [style=invis];\n", $1, prev } { prev = $1 }'
    # an edge per pair of parts, red where it points up (a violation)
    awk 'FNR == NR { rank[$1] = $2; next }
        $2 != $4 && ($4 in rank) { n[$2 " " $4]++ }
        END {
            for (k in n) {
                split(k, a, " ")
                up = rank[a[2]] > rank[a[1]] ? ", color=red, fontcolor=red, penwidth=2" : ""
                printf "  \"%s\" -> \"%s\" [label=\"%d\"%s];\n", a[1], a[2], n[k], up
            }
        }' "$tmp/rank" "$tmp/edges" | sort
    echo '}'
} >"$tmp/parts.dot"
mkdir -p "$(dirname "$out")"
dot -Tpng -Gdpi=110 "$tmp/parts.dot" -o "$out" || exit 1
echo "architecture: drew $out"
exit $status
