#!/bin/sh
# Check that the Debian packages pucker builds with are installed; install them when run as root,
# otherwise print the exact apt-get line and fail.
PKGS="build-essential pkg-config libnlopt-dev libsuitesparse-dev liblapacke-dev libopenblas-dev libhdf5-dev libcmocka-dev libjansson-dev libopenmpi-dev openmpi-bin"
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
