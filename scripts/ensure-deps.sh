#!/bin/sh
# Check that the Debian packages pucker builds with are installed; install them when run as root,
# otherwise print the exact apt-get line and fail.
#   sh scripts/ensure-deps.sh            what the build and make test need
#   sh scripts/ensure-deps.sh --python   also the Python readers of tests/test_export.sh (ASE,
#                                        VTK, h5py, matplotlib for /usr/bin/python3; CI installs
#                                        them, make test skips those checks without them)
PKGS="build-essential pkg-config libnlopt-dev libsuitesparse-dev liblapacke-dev libopenblas-dev libhdf5-dev libcmocka-dev libjansson-dev libglpk-dev libopenmpi-dev openmpi-bin libcairo2-dev"
if [ "${1:-}" = "--python" ]; then
    PKGS="$PKGS python3-h5py python3-matplotlib python3-ase python3-vtk9"
fi
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "pucker: missing Debian packages:$missing" >&2
if [ "$(id -u)" -eq 0 ]; then
    echo "pucker: installing them (apt-get)..." >&2
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >&2 || exit 1
else
    echo "pucker: run as root:  apt-get install -y$missing" >&2
    exit 1
fi
