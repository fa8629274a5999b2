#!/bin/sh
# The ground state of large periodic cells against gamma (docs/ground-state.md): `pucker search`
# (basin hopping in spin space, every state relaxed and proved) on the triangular (4,4) array,
# hexagon R = 48 (144 impurities), and the square (0,4) array, square R = 24 (144 impurities),
# from just above gamma_c to 80. Each point is one resumable catalog under results/ground-state/
# (an interrupted sweep continues where it stopped); the table of lowest states, runners-up and
# gaps goes to results/ground-state/table.md.
#   scripts/ground-state.sh [--quick] [tri|square ...]      (default: both lattices)
# --quick: hexagon R = 24 / square R = 12 (36 impurities) and a smaller budget.
# Environment: BUDGET (relaxations per point), GAMMAS_TRI, GAMMAS_SQUARE (space-separated),
# SEED (default 1), NICE (default 10). Runs one search at a time.
set -eu
cd "$(dirname "$0")/.."
QUICK=0
if [ "${1:-}" = "--quick" ]; then QUICK=1; shift; fi
LATTICES=${*:-tri square}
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

for lat in $LATTICES; do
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
EOF
