# pucker: build the library, the CLI and the tests.
#   make            library (build/libpucker.a) and CLI (./pucker)
#   make test       build and run the cmocka test suite
#   make check-asan the test suite under AddressSanitizer + UBSan (separate build tree)
#   make bench      benchmarks (see docs/performance.md); side by side with LAMMPS when lmp is
#                   installed (make bench-deps installs Debian's lammps, as root)
#   make demo       the main job on a default: relax a single impurity and a (4,4) array
#   make reproduce  the paper's measurements (data in results/, figures in docs/figures/);
#                   make reproduce-quick is the same on smaller systems
#   make catalog    regenerate the catalogs under catalog/ and their reports
#   make fuzz       libFuzzer harnesses, FUZZ_SECONDS each (default 60)
#   make deps       install the Debian packages the build needs (as root)

CC ?= cc
CFLAGS ?= -O2 -g
BUILD ?= build
PUCKER_BIN ?= pucker
override CFLAGS += -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE -MMD -MP -Iinclude -Isrc

PKGS := nlopt lapacke hdf5 cmocka jansson
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS := $(shell pkg-config --libs nlopt lapacke hdf5 jansson 2>/dev/null) -lhdf5_hl
CHOLMOD_CFLAGS := -I/usr/include/suitesparse
CHOLMOD_LIBS := -lcholmod -lsuitesparseconfig
# libgomp (CHOLMOD's own OpenMP runtime): src/stability/hessian.c switches CHOLMOD's OpenMP loops off
CHOLMOD_LIBS += -lgomp
override CFLAGS += $(PKG_CFLAGS) $(CHOLMOD_CFLAGS)
LDLIBS := $(PKG_LIBS) $(CHOLMOD_LIBS) -lopenblas -lpthread -lm
TEST_LIBS := $(shell pkg-config --libs cmocka 2>/dev/null)

# MPI (Open MPI from Debian) for src/distributed/ only (docs/scale-out.md); make MPI=0 builds
# without it (then `pucker` runs as one process even under mpirun).
MPI ?= 1
ifeq ($(MPI),1)
MPI_CFLAGS := $(shell mpicc --showme:compile 2>/dev/null)
MPI_LIBS := $(shell mpicc --showme:link 2>/dev/null)
$(BUILD)/src/distributed/%.o: override CFLAGS += -DPUCKER_MPI $(MPI_CFLAGS)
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

.PHONY: fuzz all pucker-bin test test-run check-asan bench bench-deps demo deps clean format reproduce reproduce-quick catalog
all: deps
	@$(MAKE) --no-print-directory $(PUCKER_BIN)

# Keep the test and benchmark objects: as implicit intermediates make would delete them after
# linking, and a later make racing that deletion has linked an empty object.
.SECONDARY:

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

# The energy kernel's row loops are written for SIMD (src/mechanics/energy.c): let the compiler vectorise
# them, sqrt included (-fno-math-errno only drops errno for sqrt of a negative, which never occurs
# there; no fast-math, so results stay IEEE-exact and do not depend on the vector width).
$(BUILD)/src/mechanics/energy.o: override CFLAGS += -fopenmp-simd -fno-math-errno

$(BUILD)/libpucker.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(PUCKER_BIN): $(CLI_OBJ) $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(CLI_OBJ) $(BUILD)/libpucker.a $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/tests/%.o $(TESTUTIL_OBJ) $(BUILD)/libpucker.a
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(TESTUTIL_OBJ) $(BUILD)/libpucker.a $(TEST_LIBS) $(LDLIBS)

# Tests run one executable after another; the CLI tests need ./pucker from the same build.
test: deps
	@$(MAKE) --no-print-directory test-run

test-run: $(TEST_BIN) $(PUCKER_BIN)
	@PUCKER=./$(PUCKER_BIN) sh scripts/run-tests.sh $(TEST_BIN)

check-asan: deps
	$(MAKE) BUILD=build-asan CFLAGS="-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	  LDFLAGS="-fsanitize=address,undefined" PUCKER_BIN=build-asan/pucker test-run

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

demo: all
	./pucker demo

# The paper's measurements: data in results/, figures in docs/figures/ (docs/reproduction.md).
reproduce: all
	sh scripts/reproduce.sh

reproduce-quick: all
	sh scripts/reproduce.sh --quick

# The catalogs committed under catalog/ and their reports in docs/reports/ (catalog/README.md).
catalog: all
	sh scripts/make-catalog.sh

# libFuzzer harnesses (fuzz/*.c) built with clang + ASan/UBSan, each run for FUZZ_SECONDS from the
# committed seed corpus fuzz/corpus/<harness>/ (new inputs go to build-fuzz/corpus/, not the repo).
FUZZ_SECONDS ?= 60
FUZZ_SRC := $(wildcard fuzz/*.c)
FUZZ_BIN := $(FUZZ_SRC:fuzz/%.c=build-fuzz/fuzz/%)
FUZZ_FLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=undefined
fuzz: deps
	@command -v clang >/dev/null || { echo "make fuzz needs clang: apt-get install -y clang"; exit 1; }
	$(MAKE) --no-print-directory BUILD=build-fuzz CC=clang CFLAGS="$(FUZZ_FLAGS) -fsanitize=fuzzer-no-link" build-fuzz/libpucker.a $(FUZZ_BIN)
	@failed=""; for f in $(FUZZ_BIN); do n=$$(basename $$f); mkdir -p build-fuzz/corpus/$$n; \
	  echo "== $$n ($(FUZZ_SECONDS) s)"; \
	  LSAN_OPTIONS=suppressions=fuzz/lsan.supp $$f -max_total_time=$(FUZZ_SECONDS) -close_fd_mask=2 \
	    -artifact_prefix=build-fuzz/$$n- build-fuzz/corpus/$$n fuzz/corpus/$$n || failed="$$failed $$n"; \
	  done; if [ -n "$$failed" ]; then echo "fuzz findings in:$$failed (inputs in build-fuzz/)"; exit 1; fi

build-fuzz/fuzz/%: fuzz/%.c build-fuzz/libpucker.a
	@mkdir -p $(dir $@)
	clang $(FUZZ_FLAGS) -fsanitize=fuzzer -std=c11 -D_DEFAULT_SOURCE -Iinclude -Isrc $(PKG_CFLAGS) $(CHOLMOD_CFLAGS) \
	  -o $@ $< src/cli/cli_util.c build-fuzz/libpucker.a $(LDLIBS)

# Installs missing Debian packages when run as root; otherwise prints the apt-get line.
deps:
	@sh scripts/ensure-deps.sh

format:
	clang-format -i $(LIB_SRC) $(CLI_SRC) tests/*.c include/pucker/*.h $(wildcard src/*/*.h)

clean:
	rm -rf build build-asan build-fuzz pucker

-include $(LIB_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(TEST_BIN:=.d) $(TESTUTIL_OBJ:.o=.d) $(BENCH_BIN:=.d)
