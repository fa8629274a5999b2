# pucker: build the library, the CLI and the tests.
#   make            library (build/libpucker.a, build/libpucker.so.*), CLI (./pucker), pkg-config
#                   file and man pages (build/pucker.pc, build/man/); installs nothing
#   make install    install them under PREFIX (default /usr/local; DESTDIR for staging);
#                   make uninstall removes them again
#   make test       install missing Debian packages (as root), build and run the test suite
#   make check-asan the test suite under AddressSanitizer + UBSan (separate build tree)
#   make bench      benchmarks (see docs/performance.md); side by side with LAMMPS when lmp is
#                   installed (make bench-deps installs Debian's lammps, as root)
#   make demo       install missing Debian packages (as root), build, and run the main job on a
#                   default: relax a single impurity and a (4,4) array
#   make architecture  layering check of the parts' includes, and their graph (docs/architecture.md)
#   make reproduce  the paper's measurements (data in results/, figures in docs/figures/);
#                   make reproduce-quick is the same on smaller systems
#   make catalog    regenerate the catalogs under catalog/ and their reports
#   make landscape  the metastability atlas: connect the candidate catalogs (in a scratch copy),
#                   escapes, annealing, disconnectivity graphs, the Langevin check of the rates
#   make fuzz       libFuzzer harnesses, FUZZ_SECONDS each (default 60)
#   make fuzz-long  the same harnesses, FUZZ_RUNS executions each (default 10^6; long, run
#                   under nice: docs/testing.md has the last result)
#   make mutate     mutation testing: each mutant of tests/mutants.txt built and tested in a
#                   scratch copy (build-mutate/; long: about a minute per mutant; MUTANTS="id ...")
#   make coverage   line coverage of src/ and src/cli/ by make test (gcovr; build-cov/)
#   make coverage-cli  line coverage of src/cli/ by the CLI tests alone (gcovr; build-cov/)
#   make deps       install the Debian packages the build needs (as root)
#   make format-check  clang-format --dry-run -Werror with the committed .clang-format on every
#                   tracked .c/.h: names each file and line it would change, changes nothing
#                   (make format rewrites the sources)
#   WERROR=1        (with any build target) warnings are errors, as in CI (.ci/run)
# Only deps, demo and test (and the targets that call them: check-asan, bench, fuzz) run
# scripts/ensure-deps.sh; a plain make never installs packages.

CC ?= cc
CXX ?= c++
CFLAGS ?= -O2 -g
BUILD ?= build
PUCKER_BIN ?= pucker
# Warnings: -Wall -Wextra plus the stricter set below; WERROR=1 (CI, .ci/run) makes them errors.
WARNINGS := -Wall -Wextra -Wshadow -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Wformat=2
WERROR ?= 0
ifeq ($(WERROR),1)
WARNINGS += -Werror
else ifneq ($(WERROR),0)
$(error WERROR must be 1 or 0 (got '$(WERROR)'))
endif
override CFLAGS += -std=c11 $(WARNINGS) -D_DEFAULT_SOURCE -MMD -MP -Iinclude -Isrc

# -- version (from include/pucker/version.h) and the shared library's names --
VERSION := $(shell sed -n 's/^\#define PUCKER_VERSION "\(.*\)"/\1/p' include/pucker/version.h)
VERSION_WORDS := $(subst ., ,$(VERSION))
VERSION_MAJOR := $(word 1,$(VERSION_WORDS))
VERSION_MINOR := $(word 2,$(VERSION_WORDS))
SONAME := libpucker.so.$(VERSION_MAJOR)
SO_FILE := libpucker.so.$(VERSION_MAJOR).$(VERSION_MINOR)

# -- dependencies: pkg-config where a .pc exists --
# Modules the library needs (also the Requires.private of pucker.pc), the CLI's own, the tests'.
PKGS_LIB := nlopt lapacke hdf5 openblas cairo
PKGS_CLI := jansson
PKGS_TEST := cmocka
# The Debian package behind each module, for the error message.
deb_nlopt := libnlopt-dev
deb_lapacke := liblapacke-dev
deb_hdf5 := libhdf5-dev
deb_openblas := libopenblas-dev
deb_cairo := libcairo2-dev
deb_jansson := libjansson-dev
deb_cmocka := libcmocka-dev
# SuiteSparse 5 in Debian ships no cholmod.pc: its include directory is the one fixed path.
CHOLMOD_INCDIR ?= /usr/include/suitesparse
CHOLMOD_CFLAGS := -I$(CHOLMOD_INCDIR)
# libgomp (CHOLMOD's own OpenMP runtime): src/util/threads.c switches its loops off around CHOLMOD calls
CHOLMOD_LIBS := -lcholmod -lsuitesparseconfig -lgomp
# GLPK (the cluster expansion's ground-state proofs, src/analysis/cluster_mip.c) ships no .pc
GLPK_LIBS := -lglpk
# hdf5.pc has no high-level library; its -L makes -lhdf5_hl resolve
PRIVATE_LIBS := -lhdf5_hl $(CHOLMOD_LIBS) $(GLPK_LIBS) -lpthread -lm

PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS_LIB) $(PKGS_CLI) $(PKGS_TEST) 2>/dev/null)
LIB_LIBS := $(shell pkg-config --libs $(PKGS_LIB) 2>/dev/null) $(PRIVATE_LIBS)
LDLIBS := $(shell pkg-config --libs $(PKGS_CLI) 2>/dev/null) $(LIB_LIBS)
TEST_LIBS := $(shell pkg-config --libs $(PKGS_TEST) 2>/dev/null)
override CFLAGS += $(PKG_CFLAGS) $(CHOLMOD_CFLAGS)

# The checks stop the build with the package to install. They are evaluated only when this make
# builds something itself: the goals that run scripts/ensure-deps.sh first (test, demo, ...)
# build in a sub-make, which checks after the packages were installed.
DEPS_FIRST_GOALS := deps test demo check-asan bench bench-deps fuzz fuzz-long clean format format-check \
  uninstall
BUILD_GOALS := $(filter-out $(DEPS_FIRST_GOALS),$(or $(MAKECMDGOALS),all))
pkg_missing = $(if $(shell pkg-config --exists $(1) 2>/dev/null && echo y),,$(error \
  pkg-config module '$(1)' not found: install the Debian package $(deb_$(1)) \
  (apt-get install -y $(deb_$(1)), or make deps as root)))
ifneq ($(BUILD_GOALS),)
ifeq ($(shell command -v pkg-config),)
$(error pkg-config not found: install the Debian package pkg-config (or make deps as root))
endif
$(foreach p,$(PKGS_LIB) $(PKGS_CLI),$(call pkg_missing,$(p)))
ifeq ($(wildcard /usr/include/glpk.h),)
$(error glpk.h not found: install the Debian package libglpk-dev (or make deps as root))
endif
ifeq ($(wildcard $(CHOLMOD_INCDIR)/cholmod.h),)
$(error cholmod.h not found in $(CHOLMOD_INCDIR): install the Debian package libsuitesparse-dev \
  (or set CHOLMOD_INCDIR))
endif
ifneq ($(filter test-run $(BUILD)/tests/%,$(BUILD_GOALS)),)
$(foreach p,$(PKGS_TEST),$(call pkg_missing,$(p)))
endif
endif

# -- installation directories (GNU conventions; DESTDIR is prepended to each) --
PREFIX ?= /usr/local
BINDIR ?= $(PREFIX)/bin
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
MANDIR ?= $(PREFIX)/share/man
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig

# MPI (Open MPI from Debian) for src/distributed/ only (docs/scale-out.md); make MPI=0 builds
# without it (then `pucker` runs as one process even under mpirun).
MPI ?= 1
ifeq ($(MPI),1)
MPI_CFLAGS := $(shell mpicc --showme:compile 2>/dev/null)
MPI_LIBS := $(shell mpicc --showme:link 2>/dev/null)
$(BUILD)/src/distributed/%.o: override CFLAGS += -DPUCKER_MPI $(MPI_CFLAGS)
LIB_LIBS += $(MPI_LIBS)
PRIVATE_LIBS += $(MPI_LIBS)
LDLIBS += $(MPI_LIBS)
else ifneq ($(MPI),0)
$(error MPI must be 1 or 0 (got '$(MPI)'))
endif

# Library parts, one folder each (docs/architecture.md); the CLI sits on top in src/cli/.
LIB_PARTS := util geometry mechanics stability explorer analysis theory landscape distributed
LIB_SRC := $(wildcard $(LIB_PARTS:%=src/%/*.c))
CLI_SRC := $(wildcard src/cli/*.c)
TEST_SRC := $(wildcard tests/test_*.c)
LIB_OBJ := $(LIB_SRC:%.c=$(BUILD)/%.o)
CLI_OBJ := $(CLI_SRC:%.c=$(BUILD)/%.o)
TEST_BIN := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
TESTUTIL_OBJ := $(BUILD)/tests/testutil.o
BENCH_SRC := $(wildcard bench/*.c)
BENCH_BIN := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)

# The MPI switch is checked when an object is built, not when the Makefile is read (`make all`
# runs the deps step, which installs Open MPI, before the build reads the Makefile again), and a
# change of MPI= rebuilds src/distributed/ (the stamp file holds the setting; rewritten, so newer
# than the objects, when the setting changes).
DIST_OBJ := $(filter $(BUILD)/src/distributed/%,$(LIB_OBJ))
MPI_STAMP := $(BUILD)/mpi-setting
ifneq ($(shell cat $(MPI_STAMP) 2>/dev/null),$(MPI))
$(shell mkdir -p $(BUILD) && echo $(MPI) > $(MPI_STAMP))
endif
$(DIST_OBJ): $(MPI_STAMP) | mpi-check
.PHONY: mpi-check
mpi-check:
	@[ "$(MPI)" = 0 ] || [ -n "$(strip $(MPI_LIBS))" ] || { echo "MPI=1 but mpicc is missing: install libopenmpi-dev openmpi-bin (make deps), or build with make MPI=0" >&2; exit 1; }

EXAMPLE_SRC := $(wildcard examples/*.c)
EXAMPLE_BIN := $(EXAMPLE_SRC:examples/%.c=$(BUILD)/examples/%)
TEST_SCRIPTS := $(wildcard tests/test_*.sh)
HEADERS := $(wildcard include/pucker/*.h)
MAN_STAMP := $(BUILD)/man/.stamp

.PHONY: fuzz fuzz-long all lib man test test-run check-asan bench bench-deps demo deps clean format format-check \
  reproduce reproduce-quick catalog install uninstall examples mutate coverage coverage-cli \
  cli-test-run FORCE
all: lib $(PUCKER_BIN) man

lib: $(BUILD)/libpucker.a $(BUILD)/$(SO_FILE) $(BUILD)/pucker.pc

# Keep the test and benchmark objects: as implicit intermediates make would delete them after
# linking, and a later make racing that deletion has linked an empty object.
.SECONDARY:

# The library's objects serve both libpucker.a and libpucker.so: position-independent, and with
# -fno-semantic-interposition the compiler still inlines and calls the library's own global
# functions directly, as in a non-PIC build (bench_core --quick, one thread, load 12 on 2 cores:
# 8.71 and 7.96 ns/node at R = 16, 48 against 8.90 and 8.97 before; relax --json of the (4,4)
# zigzag with FIRE and L-BFGS and threshold --hex 8 the same to the bit).
LIB_CFLAGS := -fPIC -fno-semantic-interposition
$(LIB_OBJ): override CFLAGS += $(LIB_CFLAGS)

# Objects are rebuilt when the compiler or its flags change (e.g. a tree built before the
# library was position-independent): $(BUILD)/.flags holds the last command line. It is expanded
# here, once: inside the recipe it would take the target-specific CFLAGS of whichever object
# reached .flags first (LIB_CFLAGS twice from a library object, once from a CLI object), so
# `make build/libpucker.a` and `make pucker` rewrote it in turn and rebuilt every object. -Werror
# changes no object, so WERROR=1 and a plain make share one build.
FLAGS_LINE := $(CC) $(filter-out -Werror,$(CFLAGS)) $(LIB_CFLAGS)
$(BUILD)/.flags: FORCE
	@mkdir -p $(BUILD)
	@echo '$(FLAGS_LINE)' > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(LIB_OBJ) $(CLI_OBJ): $(BUILD)/.flags

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

# The energy kernel's row loops are written for SIMD (src/mechanics/energy_rows.c): let the compiler vectorise
# them, sqrt included (-fno-math-errno only drops errno for sqrt of a negative, which never occurs
# there; no fast-math, so results stay IEEE-exact and do not depend on the vector width).
$(BUILD)/src/mechanics/energy_rows.o: override CFLAGS += -fopenmp-simd -fno-math-errno

$(BUILD)/libpucker.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

# The shared library carries its soname (libpucker.so.MAJOR) and its own dependencies, exports
# only pk_* (libpucker.map), and --no-undefined makes a symbol that nothing provides a link error
# here rather than in a user's program. The symlinks in the build tree let the tests link with
# -L$(BUILD) -lpucker.
$(BUILD)/$(SO_FILE): $(LIB_OBJ) libpucker.map
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -Wl,-soname,$(SONAME) -Wl,--no-undefined \
	  -Wl,--version-script=libpucker.map -o $@ $(LIB_OBJ) $(LIB_LIBS)
	ln -sf $(SO_FILE) $(BUILD)/$(SONAME)
	ln -sf $(SONAME) $(BUILD)/libpucker.so

# pucker.pc for the install prefix; rewritten only when its text changes (a new PREFIX).
$(BUILD)/pucker.pc: pucker.pc.in FORCE
	@mkdir -p $(BUILD)
	@sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@LIBDIR@|$(LIBDIR)|g' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|g' \
	  -e 's|@VERSION@|$(VERSION)|g' -e 's|@REQUIRES_PRIVATE@|$(PKGS_LIB)|g' \
	  -e 's|@LIBS_PRIVATE@|$(PRIVATE_LIBS)|g' pucker.pc.in > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; echo "wrote $@"; fi

$(PUCKER_BIN): $(CLI_OBJ) $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(CLI_OBJ) $(BUILD)/libpucker.a $(LDLIBS)

# Man pages (pucker(1), pucker-<command>(1)) from the commands' own --help text.
man: $(MAN_STAMP)
$(MAN_STAMP): $(PUCKER_BIN) scripts/make-man.sh
	sh scripts/make-man.sh ./$(PUCKER_BIN) $(BUILD)/man
	@touch $@

$(BUILD)/tests/%: $(BUILD)/tests/%.o $(TESTUTIL_OBJ) $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(TESTUTIL_OBJ) $(BUILD)/libpucker.a $(TEST_LIBS) $(LDLIBS)

# tests/test_oom.c fails the library's allocations one at a time (docs/testing.md): its own link
# line routes every allocation of libpucker.a through the test's wrappers.
OOM_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=strdup,--wrap=aligned_alloc
$(BUILD)/tests/test_oom: $(BUILD)/tests/test_oom.o $(TESTUTIL_OBJ) $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) $(OOM_WRAP) -o $@ $< $(TESTUTIL_OBJ) $(BUILD)/libpucker.a $(TEST_LIBS) $(LDLIBS)

# examples/: short programs on the public API, built and run by make test (tests/test_examples.sh)
examples: $(EXAMPLE_BIN)
$(BUILD)/examples/%: $(BUILD)/examples/%.o $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(BUILD)/libpucker.a $(LIB_LIBS)

# Tests run one executable after another; the CLI tests need ./pucker from the same build, the
# install test (tests/test_install.sh) the library, pucker.pc and the man pages.
test: deps
	@$(MAKE) --no-print-directory test-run

test-run: $(TEST_BIN) $(EXAMPLE_BIN) all
	@SANITIZER_LOG_DIR=$(SANITIZER_LOG_DIR) PUCKER=./$(PUCKER_BIN) PK_BUILD=$(BUILD) PK_CC="$(CC)" PK_CXX="$(CXX)" \
	  PK_CFLAGS="$(filter -O% -g -fsanitize% -fno-%,$(CFLAGS))" PK_LDFLAGS="$(LDFLAGS)" \
	  sh scripts/run-tests.sh $(TEST_BIN) $(TEST_SCRIPTS)

# Every process counts: sanitizer reports go to files under build-asan/sanitizer-logs/ (children
# of the tests and of the CLI included) and any such file fails the run (scripts/run-tests.sh).
check-asan: deps
	$(MAKE) BUILD=build-asan CFLAGS="-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	  LDFLAGS="-fsanitize=address,undefined" PUCKER_BIN=build-asan/pucker \
	  SANITIZER_LOG_DIR=build-asan/sanitizer-logs test-run

# Mutation testing (scripts/mutate.sh, docs/testing.md): never in the working tree, one job.
MUTANTS ?=
mutate: deps
	sh scripts/mutate.sh $(MUTANTS)

# Line coverage of the library and the CLI by make test, in its own build tree (gcovr from Debian:
# apt-get install -y gcovr). The table goes to stdout and build-cov/coverage.txt. Counters are
# updated atomically (the evaluation threads); objects built before that flag can still carry
# negative branch counts, which gcovr would refuse: their lines are skipped, line counts are kept.
coverage: deps
	@command -v gcovr >/dev/null || { echo "make coverage needs gcovr: apt-get install -y gcovr"; exit 1; }
	@find build-cov -name '*.gcda' -delete 2>/dev/null || true
	-$(MAKE) --no-print-directory BUILD=build-cov CFLAGS="-O0 -g --coverage -fprofile-update=atomic" LDFLAGS="--coverage" \
	  PUCKER_BIN=build-cov/pucker test-run
	gcovr --root . --object-directory build-cov --filter 'src/' --gcov-ignore-parse-errors --txt build-cov/coverage.txt \
	  --print-summary build-cov
	@cat build-cov/coverage.txt

# Line coverage of src/cli/ by the CLI tests alone (tests/test_cli*.c, tests/test_cov_cli*.c;
# about 10 min under load, docs/testing.md): the table goes to build-cov/coverage-cli.txt.
CLI_TEST_BIN := $(filter $(BUILD)/tests/test_cli% $(BUILD)/tests/test_cov_cli%,$(TEST_BIN))
coverage-cli: deps
	@command -v gcovr >/dev/null || { echo "make coverage-cli needs gcovr: apt-get install -y gcovr"; exit 1; }
	@find build-cov -name '*.gcda' -delete 2>/dev/null || true
	-$(MAKE) --no-print-directory BUILD=build-cov CFLAGS="-O0 -g --coverage -fprofile-update=atomic" LDFLAGS="--coverage" \
	  PUCKER_BIN=build-cov/pucker cli-test-run
	gcovr --root . --object-directory build-cov --filter 'src/cli/' --gcov-ignore-parse-errors \
	  --txt build-cov/coverage-cli.txt --print-summary build-cov
	@cat build-cov/coverage-cli.txt

cli-test-run: $(CLI_TEST_BIN) all
	@PUCKER=./$(PUCKER_BIN) PK_BUILD=$(BUILD) sh scripts/run-tests.sh $(CLI_TEST_BIN)

# -- install / uninstall (PREFIX, DESTDIR; directories above) --
install: all
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCLUDEDIR)/pucker \
	  $(DESTDIR)$(PKGCONFIGDIR) $(DESTDIR)$(MANDIR)/man1
	install -m 755 $(PUCKER_BIN) $(DESTDIR)$(BINDIR)/pucker
	install -m 644 $(BUILD)/libpucker.a $(DESTDIR)$(LIBDIR)/libpucker.a
	install -m 755 $(BUILD)/$(SO_FILE) $(DESTDIR)$(LIBDIR)/$(SO_FILE)
	ln -sf $(SO_FILE) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libpucker.so
	install -m 644 $(HEADERS) $(DESTDIR)$(INCLUDEDIR)/pucker/
	install -m 644 $(BUILD)/pucker.pc $(DESTDIR)$(PKGCONFIGDIR)/pucker.pc
	install -m 644 $(BUILD)/man/*.1 $(DESTDIR)$(MANDIR)/man1/

uninstall:
	rm -f $(DESTDIR)$(BINDIR)/pucker $(DESTDIR)$(LIBDIR)/libpucker.a $(DESTDIR)$(LIBDIR)/libpucker.so \
	  $(DESTDIR)$(LIBDIR)/$(SONAME) $(DESTDIR)$(LIBDIR)/$(SO_FILE) $(DESTDIR)$(PKGCONFIGDIR)/pucker.pc \
	  $(DESTDIR)$(MANDIR)/man1/pucker.1 $(DESTDIR)$(MANDIR)/man1/pucker-*.1
	rm -f $(HEADERS:include/pucker/%=$(DESTDIR)$(INCLUDEDIR)/pucker/%)
	-rmdir $(DESTDIR)$(INCLUDEDIR)/pucker 2>/dev/null

$(BUILD)/bench/%: $(BUILD)/bench/%.o $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(BUILD)/libpucker.a $(LDLIBS)

bench: deps
	@$(MAKE) --no-print-directory $(BENCH_BIN)
	./bench/run.sh

# LAMMPS for the side-by-side benchmark (bench/bench_lammps.c); as root it installs, otherwise it
# prints the apt-get line.
bench-deps:
	@command -v lmp >/dev/null 2>&1 || command -v lmp_serial >/dev/null 2>&1 || \
	  { if [ "$$(id -u)" -eq 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps; \
	    else echo "run as root: apt-get install -y lammps"; exit 1; fi; }

demo: deps
	@$(MAKE) --no-print-directory all
	./$(PUCKER_BIN) demo

# The paper's measurements: data in results/, figures in docs/figures/ (docs/reproduction.md).
reproduce: all
	sh scripts/reproduce.sh

reproduce-quick: all
	sh scripts/reproduce.sh --quick

# The ground state of large cells against gamma by pucker search (docs/ground-state.md); long:
# one search at a time under nice, resumable. ground-state-quick: 36-impurity cells.
.PHONY: ground-state ground-state-quick
ground-state: all
	sh scripts/ground-state.sh

ground-state-quick: all
	sh scripts/ground-state.sh --quick

# The metastability atlas (docs/landscape.md): the committed candidate catalogs connected in a
# scratch copy (build/landscape/), escape tables, annealing, disconnectivity graphs in
# docs/figures/, and the Langevin check of the rates; long (minutes). Not part of make test.
.PHONY: landscape
landscape: all $(BUILD)/tests/test_kinetics
	BUILD=$(BUILD) PUCKER=./$(PUCKER_BIN) sh scripts/landscape.sh

# The catalogs committed under catalog/ and their reports in docs/reports/ (catalog/README.md).
catalog: all
	sh scripts/make-catalog.sh

# The parts and their includes (docs/architecture.md): fails naming any include of a part above
# the file's own, and draws docs/figures/architecture.png with graphviz dot.
.PHONY: architecture
architecture:
	sh scripts/architecture.sh

# libFuzzer harnesses (fuzz/*.c) built with clang + ASan/UBSan, each run for FUZZ_SECONDS from the
# committed seed corpus fuzz/corpus/<harness>/ (new inputs go to build-fuzz/corpus/, not the repo).
FUZZ_SECONDS ?= 60
FUZZ_RUNS ?= 1000000
FUZZ_LIMIT ?= -max_total_time=$(FUZZ_SECONDS)
FUZZ_SRC := $(wildcard fuzz/*.c)
FUZZ_BIN := $(FUZZ_SRC:fuzz/%.c=build-fuzz/fuzz/%)
FUZZ_FLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=undefined
fuzz: deps
	@command -v clang >/dev/null || { echo "make fuzz needs clang: apt-get install -y clang"; exit 1; }
	$(MAKE) --no-print-directory BUILD=build-fuzz CC=clang CFLAGS="$(FUZZ_FLAGS) -fsanitize=fuzzer-no-link" build-fuzz/libpucker.a $(FUZZ_BIN)
	@failed=""; for f in $(FUZZ_BIN); do n=$$(basename $$f); mkdir -p build-fuzz/corpus/$$n; \
	  echo "== $$n ($(FUZZ_LIMIT))"; \
	  LSAN_OPTIONS=suppressions=fuzz/lsan.supp $$f $(FUZZ_LIMIT) -close_fd_mask=2 \
	    -artifact_prefix=build-fuzz/$$n- build-fuzz/corpus/$$n fuzz/corpus/$$n || failed="$$failed $$n"; \
	  done; if [ -n "$$failed" ]; then echo "fuzz findings in:$$failed (inputs in build-fuzz/)"; exit 1; fi

# libFuzzer ends each run with "Done N runs in S second(s)": the executions per harness. The
# per-input leak check is off here (it re-ran most catalog inputs under LeakSanitizer: 3.9 ms
# instead of 1.6 ms per input, measured); LeakSanitizer still checks the whole run at exit and
# fails it on any leak. `make fuzz` keeps the per-input check.
fuzz-long:
	$(MAKE) --no-print-directory fuzz FUZZ_LIMIT="-runs=$(FUZZ_RUNS) -detect_leaks=0"

build-fuzz/fuzz/%: fuzz/%.c build-fuzz/libpucker.a
	@mkdir -p $(dir $@)
	clang $(FUZZ_FLAGS) -fsanitize=fuzzer -std=c11 -D_DEFAULT_SOURCE -Iinclude -Isrc $(PKG_CFLAGS) $(CHOLMOD_CFLAGS) \
	  -o $@ $< src/cli/cli_util.c src/cli/cli_opts.c build-fuzz/libpucker.a $(LDLIBS)

# Installs missing Debian packages when run as root; otherwise prints the apt-get line.
deps:
	@sh scripts/ensure-deps.sh

# The same files format-check reads (every tracked .c and .h), rewritten in place.
format:
	clang-format --style=file -i $$(git ls-files -- '*.c' '*.h')

# Every .c and .h file git tracks, against the committed .clang-format; fails naming the files.
format-check:
	@command -v clang-format >/dev/null || { echo "make format-check needs clang-format: apt-get install -y clang-format" >&2; exit 1; }
	@files=$$(git ls-files -- '*.c' '*.h') && [ -n "$$files" ] || { echo "make format-check: no tracked .c/.h files (needs a git checkout)" >&2; exit 1; }; \
	  out=$$(clang-format --style=file --dry-run -Werror $$files 2>&1); st=$$?; \
	  bad=$$(printf '%s\n' "$$out" | sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: error:.*/\1/p' | sort -u); \
	  if [ -n "$$bad" ]; then echo "not formatted with .clang-format (make format, or clang-format -i FILE; clang-format --dry-run FILE shows where):" >&2; \
	    printf '  %s\n' $$bad >&2; exit 1; fi; \
	  if [ $$st -ne 0 ]; then printf '%s\n' "$$out" >&2; exit 1; fi; echo "format-check: $$(echo $$files | wc -w) files clean"

clean:
	rm -rf build build-asan build-fuzz build-cov build-mutate pucker

-include $(LIB_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(TEST_BIN:=.d) $(TESTUTIL_OBJ:.o=.d) $(BENCH_BIN:=.d) \
  $(EXAMPLE_BIN:=.d)
