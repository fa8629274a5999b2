#!/bin/sh
# make install as a user of the library sees it: staged under DESTDIR (the files and links a
# package would hold), installed into a temporary PREFIX (a program built with
# `pkg-config --cflags --libs pucker` against the shared library, and statically with
# `pkg-config --static`), every public header compiled alone as C and as C++, the man pages,
# and make uninstall leaving nothing behind.
# Run by make test with PK_MAKE, PK_BUILD, PK_CC, PK_CXX, PK_CFLAGS, PK_LDFLAGS from the build.
cd "$(dirname "$0")/.." || exit 1
. tests/shtest.sh
MAKE_=${PK_MAKE:-make}
BUILD=${PK_BUILD:-build}
CC_=${PK_CC:-cc}
CXX_=${PK_CXX:-c++}
FLAGS="${PK_CFLAGS:-} ${PK_LDFLAGS:-}"
VERSION=$(sed -n 's/^#define PUCKER_VERSION "\(.*\)"/\1/p' include/pucker/version.h)
MAJOR=${VERSION%%.*}
MINOR=$(echo "$VERSION" | cut -d. -f2)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
inst() {
    $MAKE_ --no-print-directory -s BUILD="$BUILD" PUCKER_BIN="${PUCKER:-./pucker}" "$@"
}

# -- staged: DESTDIR=$T/stage PREFIX=/opt/pucker --
S=$T/stage/opt/pucker
check "make install DESTDIR=... PREFIX=/opt/pucker succeeds" \
    inst install DESTDIR="$T/stage" PREFIX=/opt/pucker
check "staged: bin/pucker, lib/libpucker.a, lib/pkgconfig/pucker.pc, man1/pucker.1" \
    test -x "$S/bin/pucker" -a -f "$S/lib/libpucker.a" -a -f "$S/lib/pkgconfig/pucker.pc" \
    -a -f "$S/share/man/man1/pucker.1" -a -f "$S/share/man/man1/pucker-relax.1"
check "staged: libpucker.so.$MAJOR.$MINOR with links libpucker.so.$MAJOR and libpucker.so" sh -c "
    test -f $S/lib/libpucker.so.$MAJOR.$MINOR -a ! -L $S/lib/libpucker.so.$MAJOR.$MINOR &&
    test \"\$(readlink $S/lib/libpucker.so.$MAJOR)\" = libpucker.so.$MAJOR.$MINOR &&
    test \"\$(readlink $S/lib/libpucker.so)\" = libpucker.so.$MAJOR"
check "staged: the shared library's soname is libpucker.so.$MAJOR" sh -c "
    readelf -d $S/lib/libpucker.so.$MAJOR.$MINOR | grep -q 'SONAME.*\[libpucker.so.$MAJOR\]'"
check "staged: the shared library exports only the public pk_* API" sh -c "
    nm -D --defined-only $S/lib/libpucker.so.$MAJOR.$MINOR | awk '{ print \$3 }' > $T/syms &&
    grep -q '^pk_model_create\$' $T/syms && ! grep -v '^pk_' $T/syms"
check "staged: every public header is installed under include/pucker/" sh -c "
    for h in include/pucker/*.h; do cmp \$h $S/include/pucker/\$(basename \$h) || exit 1; done"
check "staged: pucker.pc names the real prefix, not DESTDIR" sh -c "
    grep -qx 'prefix=/opt/pucker' $S/lib/pkgconfig/pucker.pc &&
    grep -qx 'Version: $VERSION' $S/lib/pkgconfig/pucker.pc && ! grep -q '$T' $S/lib/pkgconfig/pucker.pc"
# pkg-config's sysroot maps the .pc's paths into the staging tree
check "staged: an example builds against the staging tree (PKG_CONFIG_SYSROOT_DIR)" sh -c "
    export PKG_CONFIG_PATH=$S/lib/pkgconfig PKG_CONFIG_SYSROOT_DIR=$T/stage &&
    $CC_ $FLAGS examples/relax_single.c \$(pkg-config --cflags --libs pucker) -o $T/staged_ex &&
    LD_LIBRARY_PATH=$S/lib $T/staged_ex 6 30 | grep -q 'stop converged'"

# -- installed: PREFIX=$T/prefix --
P=$T/prefix
export PKG_CONFIG_PATH="$P/lib/pkgconfig"
check "make install PREFIX=\$tmp succeeds" inst install PREFIX="$P"
check "pkg-config --modversion pucker is $VERSION" sh -c "
    test \"\$(pkg-config --modversion pucker)\" = $VERSION"
check "pkg-config --cflags --libs pucker: the prefix's include and lib directories" sh -c "
    pkg-config --cflags --libs pucker | tee /dev/stderr | grep -q -- '-I$P/include' &&
    pkg-config --libs pucker | grep -q -- '-L$P/lib -lpucker'"
check "examples/relax_single.c links to libpucker.so with pkg-config and runs" sh -c "
    $CC_ $FLAGS examples/relax_single.c \$(pkg-config --cflags --libs pucker) -o $T/ex_shared &&
    readelf -d $T/ex_shared | grep -q 'NEEDED.*libpucker.so.$MAJOR' &&
    LD_LIBRARY_PATH=$P/lib $T/ex_shared 12 30 > $T/shared.txt && grep -q 'stop converged' $T/shared.txt"
# The same program through the static library (libpucker.a in place of -lpucker, the rest from
# pkg-config --static) gives the same energy: the same objects, so the printed digits agree.
check "examples/relax_single.c links to libpucker.a with pkg-config --static, same result" sh -c "
    libs=\$(pkg-config --static --libs pucker | sed 's|-lpucker|$P/lib/libpucker.a|') &&
    $CC_ $FLAGS examples/relax_single.c \$(pkg-config --cflags pucker) \$libs -o $T/ex_static &&
    ! readelf -d $T/ex_static | grep -q 'NEEDED.*libpucker' &&
    $T/ex_static 12 30 > $T/static.txt && cmp $T/shared.txt $T/static.txt"
check "the installed pucker runs and reports version $VERSION" sh -c "
    test \"\$($P/bin/pucker --version)\" = 'pucker $VERSION'"
check "man pucker and man pucker-relax show the installed pages" sh -c "
    MANPATH=$P/share/man man -P cat pucker 2>/dev/null | grep -q 'pucker <command>' &&
    MANPATH=$P/share/man man -P cat pucker-relax 2>/dev/null | grep -q -- '--method'"
check "every man page formats without groff warnings" sh -c "
    for f in $P/share/man/man1/*.1; do
        w=\$(groff -man -Tutf8 -ww -z \$f 2>&1); [ -z \"\$w\" ] || { echo \"\$f: \$w\"; exit 1; }
    done"

# -- the public headers: each alone, as C11 and as C++ (extern "C"), warnings as errors --
check "each public header compiles alone as C11 (-Wall -Wextra -pedantic -Werror)" sh -c "
    for h in $P/include/pucker/*.h; do
        printf '#include <pucker/%s>\nint pk_header_test;\n' \$(basename \$h) |
        $CC_ -std=c11 -Wall -Wextra -pedantic -Werror \$(pkg-config --cflags pucker) -fsyntax-only -x c - ||
        { echo \"\$h\"; exit 1; }
    done"
check "each public header compiles alone as C++11 (-Wall -Wextra -Werror)" sh -c "
    for h in $P/include/pucker/*.h; do
        printf '#include <pucker/%s>\nint pk_header_test;\n' \$(basename \$h) |
        $CXX_ -std=c++11 -Wall -Wextra -Werror \$(pkg-config --cflags pucker) -fsyntax-only -x c++ - ||
        { echo \"\$h\"; exit 1; }
    done"
# A C++ program that calls the library links only if the headers give C linkage: the flat
# sheet at eps = 0 has zero energy (docs/model.md): up to the round-off of the reference
# positions (~1e-16 a0 per edge, squared: ~1e-32 per term on 48 nodes; 1e-24 is far above that
# and far below any real strain energy).
cat > "$T/flat.cpp" <<'EOF'
#include <cstdio>
#include <vector>
#include <pucker/pucker.h>
int main()
{
    pk_err err;
    pk_cell cell = pk_cell_hex(4);
    pk_impurities imp = {PK_IMP_SINGLE, 0, 0, 0, nullptr};
    pk_params p = {0.0, 1.0, 0.1};
    pk_model *m = pk_model_create(PK_LATTICE_TRI, &cell, &imp, &p, &err);
    if (!m)
        return 1;
    std::vector<double> x(pk_model_n_dof(m));
    pk_model_reference_state(m, x.data());
    pk_evaluator *ev = pk_evaluator_create(m, &err);
    double e = ev ? pk_energy_eval(ev, x.data(), nullptr, nullptr) : -1.0;
    std::printf("energy %g\n", e);
    pk_evaluator_destroy(ev);
    pk_model_destroy(m);
    return e >= 0.0 && e < 1e-24 ? 0 : 1;
}
EOF
check "a C++ program links to libpucker (C linkage) and runs" sh -c "
    $CXX_ $FLAGS -std=c++11 $T/flat.cpp \$(pkg-config --cflags --libs pucker) -o $T/flat &&
    LD_LIBRARY_PATH=$P/lib $T/flat"

# -- uninstall --
check "make uninstall PREFIX=\$tmp removes every installed file" sh -c "
    $MAKE_ --no-print-directory -s BUILD=$BUILD uninstall PREFIX=$P &&
    left=\$(find $P ! -type d) && echo \"left: \$left\" && [ -z \"\$left\" ]"
finish
