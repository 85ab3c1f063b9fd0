# flexid: one Makefile. Settings first; `make help` lists the targets.
#
# Layers, one folder each, each compiled with the include paths of itself and the layers below:
#   model/    the forward model          (sees model/include)
#   ident/    the identification library (sees model/include, ident/include)
#   formats/  the file formats           (sees the above and formats/include)
#   cli/      the flexid command line    (sees everything)
# so a layer cannot include a header of a layer above it; `make layers` prints the graph.

# ---------------------------------------------------------------- settings
CC         ?= cc
OPT        ?= -O2
CFLAGS     ?= $(OPT) -g
PKG_CONFIG ?= pkg-config
PREFIX     ?= /usr/local
LIBDIR     ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
MANDIR     ?= $(PREFIX)/share/man
PYTHONDIR  ?= $(PREFIX)/lib/python3/dist-packages
DESTDIR    ?=
BUILD      ?= build
# LAPACK=static (default on Debian): the reference LAPACK and BLAS archives, linked in: single
# threaded, the same bits whatever the system's BLAS alternative points to (OpenBLAS, BLIS...),
# no Fortran runtime. LAPACK=pkg-config: the system's LAPACKE from pkg-config (results may differ
# in the last digits; pin a multithreaded BLAS to one thread, e.g. OPENBLAS_NUM_THREADS=1).
LAPACK     ?= static

VERSION    := $(shell sed -n 's/^\#define FLEX_VERSION "\(.*\)"/\1/p' model/include/flex.h)
SOVERSION  := 0
WARN       := -std=c11 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Wshadow -Wconversion \
              -Wstrict-prototypes -Wmissing-prototypes -Werror=implicit-function-declaration
DEPFLAGS   := -MMD -MP

# Debian packages: `deps` what building, running and `make test` need; `deps-ci` the checking
# tools CI adds (sanitizer runtimes, valgrind, the browser for the report test).
DEBS       := gcc make libc6-dev pkgconf liblapacke-dev liblapack-dev libblas-dev libcsv-dev \
              libnlopt-dev libgsl-dev libcmocka-dev libplplot17 plplot-driver-cairo python3 python3-numpy
DEBS_CI    := clang libclang-rt-14-dev valgrind chromium

# Flags from pkg-config, expanded only where a recipe uses them (so `make deps` runs before the
# libraries exist without noise). libcsv ships no .pc file.
LAPACKE_CFLAGS = $(shell $(PKG_CONFIG) --cflags lapacke)
LAPACK_LIBDIR  = $(shell $(PKG_CONFIG) --variable=libdir lapacke)
ifeq ($(LAPACK),static)
LAPACK_LIBS    = $(LAPACK_LIBDIR)/liblapacke.a $(LAPACK_LIBDIR)/liblapack_pic.a $(LAPACK_LIBDIR)/blas/libblas.a
else
LAPACK_LIBS    = $(shell $(PKG_CONFIG) --libs lapacke lapack blas)
endif
NLOPT_CFLAGS   = $(shell $(PKG_CONFIG) --cflags nlopt)
NLOPT_LIBS     = $(shell $(PKG_CONFIG) --libs nlopt)
GSL_CFLAGS     = $(shell $(PKG_CONFIG) --cflags gsl)
GSL_LIBS       = $(shell $(PKG_CONFIG) --libs gsl)
CMOCKA_CFLAGS  = $(shell $(PKG_CONFIG) --cflags cmocka)
CMOCKA_LIBS    = $(shell $(PKG_CONFIG) --libs cmocka)
CSV_LIBS       = -lcsv
LIB_DEPS       = $(LAPACK_LIBS) $(NLOPT_LIBS) $(GSL_LIBS) $(CSV_LIBS) -lpthread -lm
# The program links GSL and libcsv from their archives (only the few routines it calls come
# in): loading libgsl.so costs the start-up of a short command about half of /bin/true's whole
# run in relocations (docs/man/flexid.1, PERFORMANCE). NLopt ships no archive: it stays shared.
GSL_LIBDIR     = $(shell $(PKG_CONFIG) --variable=libdir gsl)
PROG_DEPS      = $(LAPACK_LIBS) $(NLOPT_LIBS) $(GSL_LIBDIR)/libgsl.a $(GSL_LIBDIR)/libgslcblas.a \
                 $(GSL_LIBDIR)/libcsv.a -lpthread -lm

MODEL_INC   := -Imodel/include
IDENT_INC   := $(MODEL_INC) -Iident/include
FORMATS_INC := $(IDENT_INC) -Iformats/include
CLI_INC     := $(FORMATS_INC) -Icli

# Sanitizer build: `make sanitize` builds into build-san and runs the tests there.
SAN_FLAGS := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
# Fuzzing: libFuzzer targets built with clang, ASan and UBSan into build-fuzz; `make fuzz` runs
# each for FUZZ_TIME seconds from the seed corpus in tests/fuzz/corpus/NAME.
FUZZ_TIME   ?= 12
# `make peak-study`: simulated sweeps per row of its table
PEAK_STUDY_REPS ?= 200
FUZZ_CFLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=undefined -fsanitize=fuzzer-no-link

# ---------------------------------------------------------------- sources
MODEL_SRC   := $(wildcard model/*.c)
IDENT_SRC   := $(wildcard ident/*.c)
FORMATS_SRC := $(wildcard formats/*.c)
CLI_SRC     := $(filter-out cli/main.c,$(wildcard cli/*.c))
PUBLIC_H    := model/include/flex.h ident/include/ident.h formats/include/fio.h
LIB_OBJ     := $(MODEL_SRC:%.c=$(BUILD)/%.o) $(IDENT_SRC:%.c=$(BUILD)/%.o) $(FORMATS_SRC:%.c=$(BUILD)/%.o) \
               $(BUILD)/model/reference_arm.o
CLI_OBJ     := $(CLI_SRC:%.c=$(BUILD)/%.o)
SONAME      := libflexid.so.$(SOVERSION)
FUZZ_TARGETS := arm peaks sweep spec cli
UNIT_TESTS  := $(BUILD)/test_model $(BUILD)/test_frf $(BUILD)/test_hostile $(BUILD)/test_reduce \
               $(BUILD)/test_ident $(BUILD)/test_csvread $(BUILD)/test_threads $(BUILD)/test_gravity \
               $(BUILD)/test_sweep $(BUILD)/test_peaks $(BUILD)/test_format $(BUILD)/test_formats
CLI_TESTS   := $(BUILD)/test_cli $(BUILD)/test_fit_cli $(BUILD)/test_bode_cli $(BUILD)/test_output_cli \
               $(BUILD)/test_sweep_cli $(BUILD)/test_hardening_cli
# statistical checks and campaigns that run many fits: too slow under valgrind, so not in memcheck
TRUST_TESTS := $(BUILD)/test_trust $(BUILD)/test_campaign
CLI_UNIT_TESTS := $(BUILD)/test_report
TESTS       := $(UNIT_TESTS) $(CLI_TESTS) $(TRUST_TESTS) $(CLI_UNIT_TESTS) $(FUZZ_TARGETS:%=$(BUILD)/replay_%)

.PHONY: all test bench check-format deps deps-ci clean sanitize memcheck limits fuzz fuzzers help install uninstall \
        layers check-plplot peak-study
.SECONDARY:
all: $(BUILD)/flexid $(BUILD)/$(SONAME)

help:
	@echo "make             build $(BUILD)/flexid and the shared library $(BUILD)/libflexid.so"
	@echo "make test        run every test; ends with 'N passed, N failed'"
	@echo "make bench       model evaluation, fit and command-line figures against their goals"
	@echo "make check-format the number formatter against snprintf on 10^8 values (minutes)"
	@echo "make deps        install the Debian packages the build and tests need (as root)"
	@echo "make deps-ci     the same and the checking tools of CI (clang, valgrind, chromium)"
	@echo "make install     PREFIX=$(PREFIX) DESTDIR=...: program, libraries, headers, pkg-config, man pages"
	@echo "make uninstall   remove what make install put there"
	@echo "make layers      which folder includes which (none includes a layer above it)"
	@echo "make sanitize    build with ASan+UBSan into build-san and run the tests"
	@echo "make memcheck    the command-line tests under valgrind memcheck"
	@echo "make limits      a 1,000,000-row configurations file, a 10,000-peak fit"
	@echo "make peak-study  bias and spread of the peak estimator on simulated sweeps (minutes)"
	@echo "make fuzz        each libFuzzer target for FUZZ_TIME seconds (default 12)"
	@echo "make clean       remove build outputs"
	@echo "settings: LAPACK=static|pkg-config (default static: reference LAPACK linked in), CC, OPT, PREFIX"

# ---------------------------------------------------------------- compiling, per layer
$(BUILD)/model/%.o: model/%.c
	@mkdir -p $(dir $@)
	$(CC) $(MODEL_INC) $(LAPACKE_CFLAGS) $(DEPFLAGS) $(WARN) -fPIC $(CFLAGS) -c $< -o $@
$(BUILD)/ident/%.o: ident/%.c
	@mkdir -p $(dir $@)
	$(CC) $(IDENT_INC) $(LAPACKE_CFLAGS) $(NLOPT_CFLAGS) $(GSL_CFLAGS) $(DEPFLAGS) $(WARN) -fPIC $(CFLAGS) -c $< -o $@
$(BUILD)/formats/%.o: formats/%.c
	@mkdir -p $(dir $@)
	$(CC) $(FORMATS_INC) $(DEPFLAGS) $(WARN) -fPIC $(CFLAGS) -c $< -o $@
$(BUILD)/cli/%.o: cli/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CLI_INC) $(NLOPT_CFLAGS) $(DEPFLAGS) $(WARN) $(CFLAGS) -c $< -o $@
# tests and benchmarks may look inside the layer they test
$(BUILD)/tests/%.o: tests/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CLI_INC) -Imodel -Iident -Iformats -Itests $(LAPACKE_CFLAGS) $(CMOCKA_CFLAGS) $(NLOPT_CFLAGS) $(DEPFLAGS) $(WARN) $(CFLAGS) -c $< -o $@
$(BUILD)/bench/%.o: bench/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CLI_INC) -Imodel -Itests $(LAPACKE_CFLAGS) $(DEPFLAGS) $(WARN) $(CFLAGS) -c $< -o $@

# The reference arm is compiled in from its description file, so the two cannot drift apart.
$(BUILD)/model/reference_arm.c: arms/reference.arm
	@mkdir -p $(dir $@)
	{ echo '/* generated from arms/reference.arm by the Makefile */'; \
	  echo 'extern const char flex_reference_arm[];'; \
	  echo 'const char flex_reference_arm[] ='; \
	  sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/"/' -e 's/$$/\\n"/' $<; echo ';'; } > $@
$(BUILD)/model/reference_arm.o: $(BUILD)/model/reference_arm.c
	$(CC) $(WARN) -fPIC $(CFLAGS) -c $< -o $@

# ---------------------------------------------------------------- libraries and the program
$(BUILD)/libflexid.a: $(LIB_OBJ)
	rm -f $@
	$(AR) rcs $@ $^

# Only the public API is exported (the names the public headers declare); LAPACK and the
# internals stay inside, so a host program's own BLAS (numpy's, say) never meets ours.
$(BUILD)/libflexid.map: $(PUBLIC_H)
	@mkdir -p $(dir $@)
	{ echo '{ global:'; \
	  sed -n 's/^[A-Za-z][A-Za-z0-9_ ]*[ *]\(\(flex\|ident\|fio\)_[a-z0-9_]*\)(.*/  \1;/p' $^; \
	  echo 'local: *; };'; } > $@

$(BUILD)/$(SONAME): $(LIB_OBJ) $(BUILD)/libflexid.map
	$(CC) -shared -Wl,-soname,$(SONAME) -Wl,--version-script=$(BUILD)/libflexid.map -Wl,--no-undefined \
	    $(CFLAGS) -o $@ $(LIB_OBJ) $(LIB_DEPS)
	ln -sf $(SONAME) $(BUILD)/libflexid.so

$(BUILD)/flexid: $(BUILD)/cli/main.o $(CLI_OBJ) $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(PROG_DEPS) -ldl

# ---------------------------------------------------------------- tests
# unit tests per module; they link the static library (and look into the module's folder)
UNIT_LINK = $(CC) $(CFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(LIB_DEPS)
$(BUILD)/test_model $(BUILD)/test_frf $(BUILD)/test_hostile $(BUILD)/test_reduce $(BUILD)/test_ident \
$(BUILD)/test_threads $(BUILD)/test_gravity $(BUILD)/test_sweep $(BUILD)/test_peaks $(BUILD)/test_format: $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/tests/check_harness.o $(BUILD)/libflexid.a
	$(UNIT_LINK)
$(BUILD)/test_csvread $(BUILD)/test_formats: $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/libflexid.a
	$(UNIT_LINK)
# black-box tests of the command line: they run $(BUILD)/flexid and link nothing of ours but
# the test harness
$(CLI_TESTS) $(TRUST_TESTS): $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/tests/cli_harness.o $(BUILD)/tests/check_harness.o
	$(CC) $(CFLAGS) -o $@ $^ $(CMOCKA_LIBS) -lm
# tests of the command line's own layer (the reports, the pictures): its objects and PLplot at run time
$(CLI_UNIT_TESTS): $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/tests/check_harness.o $(CLI_OBJ) $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(LIB_DEPS) -ldl
# fuzz targets: as replay tests (every seed and regression input, in `make test`) and as fuzzers
$(BUILD)/tests/fuzz/replay_%.o: tests/fuzz/replay.c
	@mkdir -p $(dir $@)
	$(CC) $(CLI_INC) $(CMOCKA_CFLAGS) -DFUZZ_NAME=$* $(WARN) $(CFLAGS) -c $< -o $@
$(BUILD)/replay_%: $(BUILD)/tests/fuzz/fuzz_%.o $(BUILD)/tests/fuzz/replay_%.o $(CLI_OBJ) $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(CMOCKA_LIBS) $(LIB_DEPS) -ldl
$(BUILD)/fuzz_%: $(BUILD)/tests/fuzz/fuzz_%.o $(CLI_OBJ) $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -fsanitize=fuzzer -o $@ $^ $(LIB_DEPS) -ldl
fuzzers: $(FUZZ_TARGETS:%=$(BUILD)/fuzz_%)

test: $(BUILD)/flexid $(BUILD)/$(SONAME) $(TESTS)
	@FLEXID=$(BUILD)/flexid BUILD=$(BUILD) CC="$(CC)" CFLAGS="$(CFLAGS)" MAKE="$(MAKE)" \
	    sh tests/run.sh $(TESTS) -- tests/layers.sh tests/install.sh tests/python.sh tests/report.sh tests/browser.sh tests/docs.sh

layers:
	@sh tests/layers.sh

# The PLplot declarations the program loads at run time against plplot.h, where installed
# (libplplot-dev): compiling is the check.
check-plplot:
	$(CC) -std=gnu11 -Wall -Icli $(shell $(PKG_CONFIG) --cflags plplot) -fsyntax-only tests/check_plplot.c

# ---------------------------------------------------------------- benchmarks and checks
$(BUILD)/bench_model: $(BUILD)/bench/bench_model.o $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(LIB_DEPS)
$(BUILD)/bench_fit: $(BUILD)/bench/bench_fit.o $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(LIB_DEPS)

$(BUILD)/bench_pair: $(BUILD)/bench/bench_pair.o
	$(CC) $(CFLAGS) -o $@ $^

# Figures beside their goals (README, "Performance"); whole-process ones from paired runs.
bench: $(BUILD)/flexid $(BUILD)/bench_model $(BUILD)/bench_fit $(BUILD)/bench_pair
	$(BUILD)/bench_model
	sh bench/bench_cli.sh $(BUILD)/flexid $(BUILD)/bench_pair
	$(BUILD)/bench_fit $(BUILD)/flexid

# The number formatter against snprintf on 10^8 values of each kind (minutes; `make test` runs 10^6).
check-format: $(BUILD)/test_format
	$(BUILD)/test_format 100000000

sanitize:
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp UBSAN_OPTIONS=print_stacktrace=1 \
	    $(MAKE) BUILD=build-san CFLAGS="$(SAN_FLAGS)" test

# valgrind memcheck of the command-line tests: valgrind sees writes past a buffer inside LAPACK,
# which ASan cannot (LAPACK is not instrumented). Any error or leak makes flexid exit 99.
memcheck: $(BUILD)/flexid $(CLI_TESTS)
	printf '#!/bin/sh\nexec valgrind -q --error-exitcode=99 --leak-check=full --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite,indirect --suppressions=%s %s "$$@"\n' \
	    "$(CURDIR)/tests/valgrind.supp" "$(CURDIR)/$(BUILD)/flexid" > $(BUILD)/flexid-memcheck
	chmod +x $(BUILD)/flexid-memcheck
	FLEXID=$(BUILD)/flexid-memcheck sh tests/run.sh $(CLI_TESTS)

limits: $(BUILD)/flexid
	sh tests/limits.sh $(BUILD)/flexid

$(BUILD)/peak_study: $(BUILD)/tests/peak_study.o $(BUILD)/libflexid.a
	$(CC) $(CFLAGS) -o $@ $^ $(LIB_DEPS)
peak-study: $(BUILD)/peak_study
	$(BUILD)/peak_study $(PEAK_STUDY_REPS)

fuzz:
	$(MAKE) BUILD=build-fuzz CC=clang CFLAGS="$(FUZZ_CFLAGS)" fuzzers
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp sh tests/fuzz/run.sh build-fuzz $(FUZZ_TIME) $(FUZZ_TARGETS)

# ---------------------------------------------------------------- installing
$(BUILD)/flexid.pc: flexid.pc.in model/include/flex.h
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@VERSION@|$(VERSION)|' $< > $@

install: $(BUILD)/flexid $(BUILD)/$(SONAME) $(BUILD)/libflexid.a $(BUILD)/flexid.pc
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(LIBDIR)/pkgconfig $(DESTDIR)$(INCLUDEDIR)/flexid \
	    $(DESTDIR)$(MANDIR)/man1 $(DESTDIR)$(MANDIR)/man3 $(DESTDIR)$(PYTHONDIR)
	install -m 755 $(BUILD)/flexid $(DESTDIR)$(PREFIX)/bin/flexid
	install -m 755 $(BUILD)/$(SONAME) $(DESTDIR)$(LIBDIR)/libflexid.so.$(VERSION)
	ln -sf libflexid.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libflexid.so
	install -m 644 $(BUILD)/libflexid.a $(DESTDIR)$(LIBDIR)/libflexid.a
	install -m 644 $(PUBLIC_H) $(DESTDIR)$(INCLUDEDIR)/flexid/
	install -m 644 $(BUILD)/flexid.pc $(DESTDIR)$(LIBDIR)/pkgconfig/flexid.pc
	install -m 644 docs/man/flexid.1 $(DESTDIR)$(MANDIR)/man1/flexid.1
	install -m 644 docs/man/libflexid.3 $(DESTDIR)$(MANDIR)/man3/libflexid.3
	install -m 644 python/flexid.py $(DESTDIR)$(PYTHONDIR)/flexid.py

uninstall:
	rm -f $(DESTDIR)$(PREFIX)/bin/flexid $(DESTDIR)$(LIBDIR)/libflexid.so.$(VERSION) \
	    $(DESTDIR)$(LIBDIR)/$(SONAME) $(DESTDIR)$(LIBDIR)/libflexid.so $(DESTDIR)$(LIBDIR)/libflexid.a \
	    $(DESTDIR)$(LIBDIR)/pkgconfig/flexid.pc $(DESTDIR)$(MANDIR)/man1/flexid.1 \
	    $(DESTDIR)$(MANDIR)/man3/libflexid.3 $(DESTDIR)$(PYTHONDIR)/flexid.py
	rm -f $(addprefix $(DESTDIR)$(INCLUDEDIR)/flexid/,$(notdir $(PUBLIC_H)))
	-rmdir $(DESTDIR)$(INCLUDEDIR)/flexid 2>/dev/null

# ---------------------------------------------------------------- set-up
deps:
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(DEBS)

deps-ci:
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(DEBS) $(DEBS_CI)

clean:
	rm -rf build build-san build-fuzz

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
