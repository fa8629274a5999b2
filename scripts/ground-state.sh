#!/bin/sh
# The ground state of large periodic cells against gamma (docs/ground-state.md): `pucker search`
# (basin hopping in spin space, every state relaxed and proved) on the triangular (4,4) array,
# hexagon R = 48 (144 impurities), and the square (0,4) array, square R = 24 (144 impurities),
# from just above gamma_c to 80. Each point is one resumable catalog under results/ground-state/
# (an interrupted sweep continues where it stopped); the table of lowest states, runners-up and
# gaps goes to results/ground-state/table.md.
#   scripts/ground-state.sh [--quick] [tri|square|tri16 ...]   (default: all three)
# --quick: hexagon R = 24 / square R = 12 (36 impurities) and a smaller budget.
# tri16: the lowest <= 16 state of the tri (4,4) array, 16:2,2,8:++-+--+--+--+-++, against zigzag
# on large cells that hold both (hexagon R = 32 and 64, a 144-impurity cell; the 12x12 supercell
# of `tri` does not hold it): both relaxed (plbfgs + Newton, Hessian-checked) and searched
# (GAMMAS_TRI16, default 20; BUDGET16, default 60 on 64 impurities, half on 144), and searches
# from the 16-site state on its 32- and 48-site supercells (longer-period relatives); table in
# results/ground-state/tri16.md.
# Environment: BUDGET (relaxations per point), GAMMAS_TRI, GAMMAS_SQUARE (space-separated),
# SEED (default 1), NICE (default 10). Runs one search at a time.
set -eu
cd "$(dirname "$0")/.."
QUICK=0
if [ "${1:-}" = "--quick" ]; then QUICK=1; shift; fi
LATTICES=${*:-tri square tri16}
P=./pucker
OUT=results/ground-state
mkdir -p "$OUT"
SEED=${SEED:-1}
NICE=${NICE:-10}
if [ "$QUICK" = 1 ]; then
    BUDGET=${BUDGET:-24}
    TRI_CELL="--hex 24"
    SQ_CELL="--square 12"
else
    BUDGET=${BUDGET:-60}
    TRI_CELL="--hex 48"
    SQ_CELL="--square 24"
fi
# gamma_c of the (4,4) tri array on R = 48 is 15.02 (up-up-down buckles first, docs/reproduction.md);
# of the square (0,4) array about 15.4 (checkerboard first)
GAMMAS_TRI=${GAMMAS_TRI:-"15.2 16 17 20 30 40 60 80"}
GAMMAS_SQUARE=${GAMMAS_SQUARE:-"16 17 20 30 40 60 80"}

# The committed enumeration catalogs (<= 8 impurities per cell) train the cluster model at the
# gamma values where they exist.
train_for() {
    f=catalog/$1_g$2_enum.h5
    [ -f "$f" ] && printf -- '--train %s' "$f" || true
}

# -- tri16: the 16-site state on large cells --
K16="16:2,2,8:++-+--+--+--+-++"
GAMMAS_TRI16=${GAMMAS_TRI16:-"20 30 60"}
BUDGET16=${BUDGET16:-60}
# the 144-impurity cell and the relatives only at these (the <= 16 enumeration exists at 20)
GAMMAS_TRI16_FULL=${GAMMAS_TRI16_FULL:-20}
# where the two cross: both relaxed on hexagon R = 32 only
GAMMAS_TRI16_CROSS=${GAMMAS_TRI16_CROSS:-"15.2 17 22 24 25 26 28 40 80"}
# cells holding both states, host components: hexagon R = 32 (8x8, 64 impurities), the most
# compact 144-impurity cell (HNF 2,10,72; shortest vector 11.1 b1) and hexagon R = 64 (256);
# the 16-site cell's supercells of index 2 and 3 (HNF 4,4,8 2,2,16 2,10,16; 6,6,8 2,2,24
# 2,10,24 2,18,24)
TRI16_RELAX="hex32:--hex=32 c144:--cell=-32,88,-96,48 hex64:--hex=64"
TRI16_REL="r32a:-32,16,0,-48 r32b:0,24,-64,32 r32c:-32,40,-32,-8 r48a:32,8,-32,64 \
r48b:0,24,-96,48 r48c:-32,16,0,-72 r48d:-32,40,-32,-32"
tri16_relax() {
    g=$1; shift
    for c in "$@"; do
        name=${c%%:*}; cell=$(echo "${c#*:}" | tr '=' ' ')
        for st in zigzag "$K16"; do
            tag=tri16_relax_${name}_g${g}_$( [ "$st" = zigzag ] && echo zigzag || echo s16 )
            [ -s "$OUT/$tag.json" ] && continue
            echo "ground-state: tri16 relax $st on $name, gamma $g" >&2
            # shellcheck disable=SC2086
            nice -n "$NICE" $P relax --lattice tri --array 4,4 $cell --gamma "$g" --pattern "$st" \
                --method plbfgs --polish --check --json > "$OUT/$tag.json" 2> "$OUT/$tag.log"
        done
    done
}
tri16() {
    g=$1
    full=0
    for f in $GAMMAS_TRI16_FULL; do [ "$f" = "$g" ] && full=1; done
    # shellcheck disable=SC2086
    if [ $full = 1 ]; then tri16_relax "$g" $TRI16_RELAX; else tri16_relax "$g" hex32:--hex=32; fi
    half=$((BUDGET16 / 2))
    runs="hex32_named:--hex=32:$BUDGET16:--named hex32_start16:--hex=32:$BUDGET16:--start=$K16"
    [ $full = 1 ] && runs="$runs c144_named:--cell=-32,88,-96,48:$half:--named \
c144_start16:--cell=-32,88,-96,48:$half:--start=$K16"
    for run in $runs; do
        name=${run%%:*}; rest=${run#*:}; cell=$(echo "${rest%%:*}" | tr '=' ' '); rest=${rest#*:}
        b=${rest%%:*}; start=$(echo "${rest#*:}" | tr '=' ' ')
        # shellcheck disable=SC2086
        tri16_search "${name}_g${g}" "$g" "$b" $cell $start
    done
    [ $full = 1 ] || return 0
    for c in $TRI16_REL; do
        tri16_search "${c%%:*}_start16_g${g}" "$g" "$BUDGET16" --cell "${c#*:}" --start "$K16"
    done
}
tri16_search() {
    tag=tri16_search_$1_s${SEED}; g=$2; b=$3; shift 3
    cat=$OUT/$tag.h5
    mode=""
    [ -f "$cat" ] && mode="--resume"
    echo "ground-state: tri16 search $tag (budget $b)" >&2
    # shellcheck disable=SC2086
    nice -n "$NICE" $P search --lattice tri --array 4,4 "$@" --gamma "$g" --budget "$b" \
        --seed "$SEED" $(train_for tri_4_4 "$g") --catalog "$cat" $mode --json \
        > "$OUT/$tag.json" 2> "$OUT/$tag.log"
}

for lat in $LATTICES; do
    if [ "$lat" = tri16 ]; then
        for g in $GAMMAS_TRI16; do tri16 "$g"; done
        for g in $GAMMAS_TRI16_CROSS; do tri16_relax "$g" hex32:--hex=32; done
        continue
    fi
    case $lat in
    tri) ARR="--lattice tri --array 4,4"; CELL=$TRI_CELL; GAMMAS=$GAMMAS_TRI; NAME=tri_4_4 ;;
    square) ARR="--lattice square --array 0,4"; CELL=$SQ_CELL; GAMMAS=$GAMMAS_SQUARE; NAME=square_0_4 ;;
    *) echo "ground-state: unknown lattice '$lat' (tri or square)" >&2; exit 2 ;;
    esac
    for g in $GAMMAS; do
        tag=${NAME}_$(echo "$CELL" | tr -d ' -')_g${g}_s${SEED}
        cat=$OUT/$tag.h5
        mode=""
        [ -f "$cat" ] && mode="--resume"
        echo "ground-state: $lat gamma $g ($CELL, budget $BUDGET) -> $cat" >&2
        # shellcheck disable=SC2086
        nice -n "$NICE" $P search $ARR $CELL --gamma "$g" --budget "$BUDGET" --seed "$SEED" \
            --named $(train_for "$NAME" "$g") --catalog "$cat" $mode --json \
            > "$OUT/$tag.json" 2> "$OUT/$tag.log"
    done
done

# -- the table --
python3 - "$OUT" <<'EOF'
import glob, json, os, sys
out = sys.argv[1]
rows = []
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    if os.path.basename(f).startswith("tri16_"):
        continue  # the tri16 part has its own table
    with open(f) as fh:
        text = fh.read().strip()
    if not text:
        continue
    d = json.loads(text)
    lat = os.path.basename(f).split("_")[0]
    low = d.get("lowest", [])
    e0 = d["energy_per_impurity"]
    name = lambda m: m.get("state_name") or m["key"]
    # the runner-up overall (on a large cell often the ground state with one defect: gap * N is
    # the defect's energy) and the lowest other phase (a pattern whose period is smaller than the
    # cell, i.e. a competing periodic state)
    ru = low[1] if len(low) > 1 else None
    ph = next((m for m in low[1:] if int(m["key"].split(":")[0]) < d["n_impurities"]), None)
    rows.append((lat, d["gamma"], d["n_impurities"], d["state_name"] or d["key"], e0,
                 name(ru) if ru else "", ru["energy_per_impurity"] - e0 if ru else None,
                 name(ph) if ph else "", ph["energy_per_impurity"] - e0 if ph else None,
                 d["relaxations"], d["found_at"], d["n_minima"]))
rows.sort(key=lambda r: (r[0], r[2], r[1]))
g = lambda v: "%.3g" % v if v is not None else ""
with open(os.path.join(out, "table.md"), "w") as t:
    t.write("| lattice | gamma | impurities | lowest state | E/N | runner-up | gap | lowest other "
            "phase | gap | relaxations | found at | minima |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        t.write("| %s | %g | %d | %s | %.12g | %s | %s | %s | %s | %d | %d | %d |\n" %
                (r[0], r[1], r[2], r[3], r[4], r[5], g(r[6]), r[7], g(r[8]), r[9], r[10], r[11]))
print(open(os.path.join(out, "table.md")).read())

# -- tri16: the relaxations and searches of the 16-site state against zigzag --
K16 = "16:2,2,8:++-+--+--+--+-++"
with open(os.path.join(out, "tri16.md"), "w") as t:
    t.write("| run | impurities | state | E/N | minimum (Hessian) | E/N - E/N(zigzag) |\n"
            "|---|---|---|---|---|---|\n")
    for f in sorted(glob.glob(os.path.join(out, "tri16_relax_*_zigzag.json"))):
        z = json.load(open(f))
        try:
            s16 = json.load(open(f.replace("_zigzag.json", "_s16.json")))
        except (OSError, ValueError):
            continue
        for nm, d in (("zigzag", z), (K16, s16)):
            n = d["n_impurities"]
            t.write("| %s | %d | %s | %.15g | %s | %.4g |\n" %
                    (os.path.basename(f)[12:-12], n, nm, d["energy"] / n,
                     d["check"]["is_minimum"], d["energy"] / n - z["energy"] / z["n_impurities"]))
    t.write("\n| search | impurities | lowest | E/N | zigzag - lowest | runner-up (gap) | "
            "relaxations, found at |\n|---|---|---|---|---|---|---|\n")
    for f in sorted(glob.glob(os.path.join(out, "tri16_search_*.json"))):
        text = open(f).read().strip()
        if not text:
            continue
        d = json.loads(text)
        low = d.get("lowest", [])
        e0 = d["energy_per_impurity"]
        zz = next((m for m in low if m["state_name"] == "zigzag"), None)
        ru = low[1] if len(low) > 1 else None
        t.write("| %s | %d | %s | %.13g | %s | %s | %d, %d |\n" %
                (os.path.basename(f)[13:-5], d["n_impurities"], d["state_name"] or d["key"], e0,
                 "%.4g" % (zz["energy_per_impurity"] - e0) if zz else "not found",
                 "%s (%.3g)" % (ru["state_name"] or ru["key"][:40], ru["energy_per_impurity"] - e0)
                 if ru else "", d["relaxations"], d["found_at"]))
print(open(os.path.join(out, "tri16.md")).read())
EOF
