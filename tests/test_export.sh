#!/bin/sh
# pucker export read back by the real readers: ASE for extended XYZ, VTK for .vtp and .pvd,
# Python's csv, each compared with the HDF5 file read by h5py (tests/export_readers.py); and
# the Python example of docs/python.md run as it stands there. The readers are Debian's
# python3-ase, python3-vtk9, python3-h5py and python3-matplotlib for /usr/bin/python3
# (scripts/ensure-deps.sh --python installs them, .ci/run does); without them these checks are
# skipped with a message naming the missing packages.
cd "$(dirname "$0")/.." || exit 1
. tests/shtest.sh
P=${PUCKER:-./pucker}
PY=${PK_PYTHON:-/usr/bin/python3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# -- the command's own errors (need no Python) --
"$P" relax --hex 6 --gamma 30 --save "$T/s.h5" --quiet > /dev/null 2>&1
"$P" candidates --array 2,2 --hex 4 --gamma 40 --catalog "$T/c.h5" --quiet > /dev/null 2>&1
check "export --format pdb: exit 2 naming the format" sh -c "
    $P export $T/s.h5 --format pdb 2> $T/err; [ \$? -eq 2 ] && grep -q \"'pdb'\" $T/err"
check "export of a catalog as vtp without --out NAME.pvd: exit 2" sh -c "
    $P export $T/c.h5 --format vtp > /dev/null 2> $T/err; [ \$? -eq 2 ] && grep -q pvd $T/err"
check "export --minimum beyond the catalog: exit 2 naming the count" sh -c "
    $P export $T/c.h5 --format xyz --minimum 99 2> $T/err; [ \$? -eq 2 ] && grep -q 'minima' $T/err"
check "export of a file that is neither: exit 2" sh -c "
    echo junk > $T/junk.h5; $P export $T/junk.h5 --format csv 2> $T/err; [ \$? -eq 2 ]"

missing=""
for mod in h5py:python3-h5py ase:python3-ase vtk:python3-vtk9 matplotlib:python3-matplotlib; do
    "$PY" -c "import ${mod%%:*}" 2> /dev/null || missing="$missing ${mod#*:}"
done
if [ -n "$missing" ]; then
    skip "ASE/VTK/h5py checks: $PY lacks$missing (apt-get install -y$missing, or sh scripts/ensure-deps.sh --python as root)"
    finish
fi
R="$PY tests/export_readers.py"

check "state as extended XYZ: ASE reads positions, energy, pbc, heights, spins" sh -c "
    $P export $T/s.h5 --format xyz --out $T/s.xyz && $R xyz_state $T/s.h5 $T/s.xyz"
check "catalog as extended XYZ: one ASE frame per minimum with its energy" sh -c "
    $P export $T/c.h5 --format xyz --out $T/c.xyz && $R xyz_catalog $T/c.h5 $T/c.xyz"
check "state as VTP: VTK reads points, triangles, heights, per-face bending energy" sh -c "
    $P export $T/s.h5 --format vtp --out $T/s.vtp && $R vtp_state $T/s.h5 $T/s.vtp"
check "catalog as VTP series: the .pvd lists one VTK-readable file per minimum" sh -c "
    mkdir -p $T/series && $P export $T/c.h5 --format vtp --out $T/series/minima.pvd 2> /dev/null &&
    $R pvd_catalog $T/c.h5 $T/series/minima.pvd"
check "state as CSV: one row per node, positions and energies" sh -c "
    $P export $T/s.h5 --format csv > $T/s.csv && $R csv_state $T/s.h5 $T/s.csv"

# -- docs/python.md: its first python block, run as written --
awk '/^```python$/ { n++; if (n == 1) { f = 1; next } } /^```$/ { f = 0 } f' docs/python.md \
    > "$T/pucker_plot.py"
check "docs/python.md example runs and writes a PNG" sh -c "
    $PY $T/pucker_plot.py $T/s.h5 $T/c.h5 $T/plot.png > $T/plot.txt && $R png $T/plot.png"
# its energy ladder (h5py) is pucker catalog list's dE/N column (the library), to the printed digits
check "docs/python.md example: the energy ladder equals pucker catalog list" sh -c "
    sed -n 's/.*dE\/N = \([0-9.e+-]*\).*/\1/p' $T/plot.txt > $T/py.txt &&
    $P catalog list $T/c.h5 | awk '/^ +[0-9]/ { print \$2 }' > $T/cli.txt &&
    [ -s $T/py.txt ] && paste $T/py.txt $T/cli.txt | tee /dev/stderr |
    awk '{ d = \$1 - \$2; if (d < 0) d = -d; if (d > 1e-12 + 1e-6 * (\$2 < 0 ? -\$2 : \$2)) exit 1 }' &&
    [ \$(wc -l < $T/py.txt) -eq \$(wc -l < $T/cli.txt) ]"
finish
