# flexid: one Makefile. Settings first; `make help` lists the targets.
CC       ?= cc
OPT      ?= -O2
CFLAGS   ?= $(OPT) -g
WARN     := -std=c11 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Wshadow -Wconversion \
            -Wstrict-prototypes -Wmissing-prototypes -Werror=implicit-function-declaration
CPPFLAGS += -Imodel -Iident -I/usr/include/plplot -MMD -MP
# Reference LAPACK and BLAS, linked statically by path: single-threaded, the same whatever the
# system's BLAS alternative points to, and no shared-library start-up cost per process.
MULTIARCH:= $(shell gcc -dumpmachine)
LAPACK   := /usr/lib/$(MULTIARCH)/liblapacke.a /usr/lib/$(MULTIARCH)/lapack/liblapack.a \
            /usr/lib/$(MULTIARCH)/blas/libblas.a $(shell gcc -print-file-name=libgfortran.a) \
            $(shell gcc -print-file-name=libquadmath.a)
LDLIBS   := $(LAPACK) -lm
CLI_LIBS := -lcsv -lnlopt -lplplot -lpthread $(LDLIBS)
TEST_LIBS:= -lcmocka
BUILD    ?= build
DEBS     := build-essential gfortran liblapacke-dev liblapack-dev libblas-dev libcsv-dev \
            libnlopt-dev libcmocka-dev libplplot-dev plplot-driver-cairo clang \
            libclang-rt-14-dev valgrind

# Sanitizer build: `make sanitize` builds into build-san and runs the tests there.
SAN_FLAGS := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all

MODEL_SRC := model/arm.c model/eval.c model/kin.c model/track.c model/assign.c model/frf.c
IDENT_SRC := ident/cli.c ident/csvread.c ident/peaks.c ident/fit.c ident/spec.c ident/output.c \
             ident/sweep.c ident/response.c ident/plot.c \
             ident/cmd_freq.c ident/cmd_kin.c ident/cmd_fit.c ident/cmd_simulate.c ident/cmd_bode.c \
             ident/cmd_peaks.c ident/cmd_map.c
MODEL_OBJ := $(MODEL_SRC:%.c=$(BUILD)/%.o) $(BUILD)/reference_arm.o
IDENT_OBJ := $(IDENT_SRC:%.c=$(BUILD)/%.o)
# the identification without the commands (for benchmarks and tests)
IDENT_LIB_OBJ := $(filter-out $(BUILD)/ident/cmd_%.o,$(IDENT_OBJ))
FUZZ_TARGETS := arm peaks sweep spec cli
TESTS     := $(BUILD)/test_model $(BUILD)/test_frf $(BUILD)/test_hostile $(BUILD)/test_csvread \
             $(BUILD)/test_cli $(BUILD)/test_fit_cli $(BUILD)/test_bode_cli $(FUZZ_TARGETS:%=$(BUILD)/replay_%)

# Fuzzing: libFuzzer targets built with clang, ASan and UBSan into build-fuzz; `make fuzz` runs
# each for FUZZ_TIME seconds from the seed corpus in tests/fuzz/corpus/NAME.
FUZZ_TIME  ?= 12
FUZZ_CFLAGS := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=undefined -fsanitize=fuzzer-no-link

.PHONY: all test bench deps clean sanitize memcheck limits fuzz fuzzers help
.SECONDARY:
all: $(BUILD)/flexid

help:
	@echo "make            build $(BUILD)/flexid"
	@echo "make test       run every test; ends with 'N passed, N failed'"
	@echo "make bench      model evaluation and CLI throughput figures"
	@echo "make deps       install the Debian packages the build and tests need (root)"
	@echo "make sanitize   build with ASan+UBSan into build-san and run the tests"
	@echo "make memcheck   the command-line tests under valgrind memcheck"
	@echo "make limits     a 1,000,000-row configurations file, a 10,000-peak fit"
	@echo "make fuzz       each libFuzzer target for FUZZ_TIME seconds (default 12)"
	@echo "make clean      remove build outputs"

$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(WARN) $(CFLAGS) -c $< -o $@

# The reference arm is compiled in from its description file, so the two cannot drift apart.
$(BUILD)/reference_arm.c: arms/reference.arm
	@mkdir -p $(dir $@)
	{ echo '/* generated from arms/reference.arm by the Makefile */'; \
	  echo 'extern const char flex_reference_arm[];'; \
	  echo 'const char flex_reference_arm[] ='; \
	  sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/"/' -e 's/$$/\\n"/' $<; echo ';'; } > $@
$(BUILD)/reference_arm.o: $(BUILD)/reference_arm.c
	$(CC) $(WARN) $(CFLAGS) -c $< -o $@

$(BUILD)/libflexmodel.a: $(MODEL_OBJ)
	$(AR) rcs $@ $^

$(BUILD)/flexid: $(BUILD)/ident/main.o $(IDENT_OBJ) $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -o $@ $^ $(CLI_LIBS)

MODEL_TESTS := $(BUILD)/test_model $(BUILD)/test_frf $(BUILD)/test_hostile
$(MODEL_TESTS): $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/tests/check_harness.o \
                $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -o $@ $^ $(TEST_LIBS) $(LDLIBS)
$(BUILD)/test_csvread: $(BUILD)/tests/test_csvread.o $(BUILD)/ident/csvread.o
	$(CC) $(CFLAGS) -o $@ $^ $(TEST_LIBS) -lcsv
# black-box tests of the command line: they run $(BUILD)/flexid and link nothing of ours but
# the test harness
CLI_TESTS := $(BUILD)/test_cli $(BUILD)/test_fit_cli $(BUILD)/test_bode_cli
$(CLI_TESTS): $(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/tests/cli_harness.o \
              $(BUILD)/tests/check_harness.o
	$(CC) $(CFLAGS) -o $@ $^ $(TEST_LIBS) -lm
# fuzz targets: as replay tests (every seed and regression input, in `make test`) and as fuzzers
$(BUILD)/tests/fuzz/replay_%.o: tests/fuzz/replay.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DFUZZ_NAME=$* $(WARN) $(CFLAGS) -c $< -o $@
$(BUILD)/replay_%: $(BUILD)/tests/fuzz/fuzz_%.o $(BUILD)/tests/fuzz/replay_%.o $(IDENT_OBJ) $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -o $@ $^ $(TEST_LIBS) $(CLI_LIBS)
$(BUILD)/fuzz_%: $(BUILD)/tests/fuzz/fuzz_%.o $(IDENT_OBJ) $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -fsanitize=fuzzer -o $@ $^ $(CLI_LIBS)
fuzzers: $(FUZZ_TARGETS:%=$(BUILD)/fuzz_%)

$(BUILD)/bench_model: $(BUILD)/bench/bench_model.o $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)
$(BUILD)/bench_fit: $(BUILD)/bench/bench_fit.o $(IDENT_LIB_OBJ) $(BUILD)/libflexmodel.a
	$(CC) $(CFLAGS) -o $@ $^ $(CLI_LIBS)

test: $(BUILD)/flexid $(TESTS)
	@FLEXID=$(BUILD)/flexid sh tests/run.sh $(TESTS)

bench: $(BUILD)/flexid $(BUILD)/bench_model $(BUILD)/bench_fit
	$(BUILD)/bench_model
	sh bench/bench_cli.sh $(BUILD)/flexid
	$(BUILD)/bench_fit $(BUILD)/flexid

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

fuzz:
	$(MAKE) BUILD=build-fuzz CC=clang CFLAGS="$(FUZZ_CFLAGS)" fuzzers
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp sh tests/fuzz/run.sh build-fuzz $(FUZZ_TIME) $(FUZZ_TARGETS)

deps:
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(DEBS)

clean:
	rm -rf build build-san build-fuzz

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
