# Footfall: walk animation over arbitrary terrain.
#
#   make            the engine library and the footfall command (build/)
#   make deps       install the missing Debian packages (apt-get, as root)
#   make demo       walk a biped and a spider over generated hills
#   make test       unit, sanitizer, valgrind and command tests
#   make bench      the engine benchmark beside nanoflann (build/bench/engine.json), then
#                   the farm's beside a raw ZeroMQ round trip (build/bench/farm.json);
#                   BENCH_FLAGS=--farm-only (or --engine-only, --quick) runs a part
#   make fuzz       each libFuzzer target (clang) for FUZZ_SECONDS (default 60) from its
#                   corpus (tests/fuzz/corpus/); crashes go to build/fuzz/crashes/
#   make reliability  faults (kills, stops, restarts, partitions, delay, loss), 32 clients
#                   load, libFuzzer and a live malformed-traffic corpus, at full scale: a
#                   table and build/reliability.json (`make test` runs a short version)
#   make install    PREFIX=/usr/local DESTDIR=
#   make format-check, make docs

CC      ?= cc
CXX     ?= c++
PREFIX  ?= /usr/local
DESTDIR ?=
BUILD   ?= build

# Debian installs every dependency's headers under /usr/include, so plain -l
# flags suffice, and they do not depend on pkg-config having run before
# `make deps` installed anything.
ENGINE_LIBS := -lsodium -ljansson -lassimp
FARM_LIBS   := -lczmq -lzmq -lmsgpackc -lmicrohttpd

WARN     := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wvla
CFLAGS   ?= -O2 -g
# Debian 12's GCC 12 drops (double) (float) x round trips when its SLP
# vectorizer combines them (seen in ff_rig.c: rigs were not rounded to float32
# at -O2), and those round trips are how Footfall makes its output the same
# bytes everywhere. Keep that pass off until the compiler is fixed.
NUMERIC  := -fno-tree-slp-vectorize
ALL_CFLAGS = -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(WARN) $(NUMERIC) $(CFLAGS) \
             -Iengine -Iengine/writers -Iproto -Ibroker -Iworker -Itests/unit -I$(BUILD)/gen -MMD -MP
LDLIBS   := $(ENGINE_LIBS) $(FARM_LIBS) -lm -lpthread

SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

ENGINE_SRC := $(sort $(wildcard engine/*.c engine/writers/*.c))
# The farm: the protocol codec and client (proto/), the broker and the worker.
# Each program's main.c stays out of its library, so tests can start the
# broker and the worker in-process as actors.
PROTO_SRC  := $(sort $(wildcard proto/*.c))
BROKER_SRC := $(filter-out broker/main.c,$(sort $(wildcard broker/*.c)))
WORKER_SRC := $(filter-out worker/main.c,$(sort $(wildcard worker/*.c)))
FARM_SRC   := $(PROTO_SRC) $(BROKER_SRC) $(WORKER_SRC)
CLI_SRC    := $(sort $(wildcard clients/cli/*.c))
UNIT_SRC   := $(sort $(wildcard tests/unit/*.c))
HELP_TXT   := $(sort $(wildcard clients/cli/help/*.txt))

# Two flavours of every object: plain, and ASan + UBSan for the tests.
obj     = $(patsubst %.c,$(BUILD)/obj/%.o,$(1))
san_obj = $(patsubst %.c,$(BUILD)/san/%.o,$(1))

LIB     := $(BUILD)/lib/libfootfall.a
SAN_LIB := $(BUILD)/san/libfootfall.a
FARM_LIB     := $(BUILD)/lib/libfootfall-farm.a
SAN_FARM_LIB := $(BUILD)/san/libfootfall-farm.a
CLI     := $(BUILD)/bin/footfall
SAN_CLI := $(BUILD)/san/bin/footfall
BROKER  := $(BUILD)/bin/footfall-broker
WORKER  := $(BUILD)/bin/footfall-worker
SAN_BROKER := $(BUILD)/san/bin/footfall-broker
SAN_WORKER := $(BUILD)/san/bin/footfall-worker
UNIT    := $(BUILD)/bin/footfall-unit
SAN_UNIT:= $(BUILD)/san/bin/footfall-unit
HELP_H  := $(BUILD)/gen/ff_help_text.h
# Web assets compiled into the programs (tools/embed-files.sh): three.js and
# the viewer for `footfall preview` pages, the broker's dashboard page. three.js
# comes from the npm registry, pinned by clients/preview/package-lock.json.
PREVIEW_NPM    := clients/preview/node_modules/.package-lock.json
PREVIEW_ASSETS := ff_asset_three_js=clients/preview/node_modules/three/build/three.module.min.js \
                  ff_asset_orbit_js=clients/preview/node_modules/three/examples/jsm/controls/OrbitControls.js \
                  ff_asset_viewer_js=clients/preview/viewer.js \
                  ff_asset_page_html=clients/preview/page.html
PREVIEW_H      := $(BUILD)/gen/ff_preview_assets.h
DASHBOARD_ASSETS := ff_asset_dashboard_html=broker/dashboard.html
DASHBOARD_H    := $(BUILD)/gen/ff_dashboard_assets.h
GEN_H   := $(HELP_H) $(PREVIEW_H) $(DASHBOARD_H)

.PHONY: all deps demo test test-quick regen pictures reliability-readme bench fuzz reliability install format format-check docs clean
.DEFAULT_GOAL := all

all: $(LIB) $(CLI) $(if $(wildcard broker/main.c),$(BROKER)) $(if $(wildcard worker/main.c),$(WORKER))
SAN_PROGRAMS = $(SAN_CLI) $(if $(wildcard broker/main.c),$(SAN_BROKER)) $(if $(wildcard worker/main.c),$(SAN_WORKER))

deps:
	@tools/deps.sh

$(BUILD)/obj/%.o: %.c | $(GEN_H)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/san/%.o: %.c | $(GEN_H)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(SAN_FLAGS) -c $< -o $@

$(HELP_H): $(HELP_TXT) tools/embed-help.sh
	@mkdir -p $(dir $@)
	tools/embed-help.sh $(HELP_TXT) > $@.tmp && mv $@.tmp $@

$(PREVIEW_NPM): clients/preview/package-lock.json
	cd clients/preview && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error
	@touch $@

# the npm files come with `npm ci`
$(filter clients/preview/node_modules/%,$(foreach a,$(PREVIEW_ASSETS),$(lastword $(subst =, ,$(a))))): $(PREVIEW_NPM) ;

$(PREVIEW_H): $(PREVIEW_NPM) $(foreach a,$(PREVIEW_ASSETS),$(lastword $(subst =, ,$(a)))) tools/embed-files.sh
	@mkdir -p $(dir $@)
	@tools/embed-files.sh FF_PREVIEW_ASSETS_H_INCLUDED $(PREVIEW_ASSETS) > $@.tmp && mv $@.tmp $@

$(DASHBOARD_H): $(foreach a,$(DASHBOARD_ASSETS),$(lastword $(subst =, ,$(a)))) tools/embed-files.sh
	@mkdir -p $(dir $@)
	@tools/embed-files.sh FF_DASHBOARD_ASSETS_H_INCLUDED $(DASHBOARD_ASSETS) > $@.tmp && mv $@.tmp $@

$(LIB): $(call obj,$(ENGINE_SRC))
	@mkdir -p $(dir $@)
	$(AR) rcs $@ $^

$(SAN_LIB): $(call san_obj,$(ENGINE_SRC))
	@mkdir -p $(dir $@)
	$(AR) rcs $@ $^

$(FARM_LIB): $(call obj,$(FARM_SRC))
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(SAN_FARM_LIB): $(call san_obj,$(FARM_SRC))
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(CLI): $(call obj,$(CLI_SRC)) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(SAN_CLI): $(call san_obj,$(CLI_SRC)) $(SAN_FARM_LIB) $(SAN_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(SAN_FLAGS) -o $@ $^ $(LDLIBS)

$(BROKER): $(call obj,broker/main.c) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(SAN_BROKER): $(call san_obj,broker/main.c) $(SAN_FARM_LIB) $(SAN_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(SAN_FLAGS) -o $@ $^ $(LDLIBS)

$(WORKER): $(call obj,worker/main.c) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(SAN_WORKER): $(call san_obj,worker/main.c) $(SAN_FARM_LIB) $(SAN_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(SAN_FLAGS) -o $@ $^ $(LDLIBS)

$(UNIT): $(call obj,$(UNIT_SRC)) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(SAN_UNIT): $(call san_obj,$(UNIT_SRC)) $(SAN_FARM_LIB) $(SAN_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(SAN_FLAGS) -o $@ $^ $(LDLIBS)

# ---------------------------------------------------------------------------

# deps first, then a fresh make, so a machine that had nothing builds in one go.
demo: deps
	@$(MAKE) --no-print-directory all
	@tools/demo.sh $(CLI)

test: deps
	@$(MAKE) --no-print-directory all $(UNIT) $(SAN_UNIT) $(SAN_PROGRAMS) $(FUZZ_REPLAY) $(CANARIES)
	@tests/run --build $(BUILD)

test-quick: all $(UNIT) $(SAN_UNIT) $(SAN_PROGRAMS) $(FUZZ_REPLAY) $(CANARIES)
	@tests/run --build $(BUILD) --quick

# Rewrite the expected files from what the code writes now: the writers'
# goldens, proto/examples.md, the MEL tool's goldens and pictures. Never part
# of a test run (tests/run refuses these switches), and it reports no passes:
# what it rewrote is for you to read (git diff) before committing.
regen: all $(UNIT)
	@tools/regen.sh $(BUILD)

# The pictures of README.md and docs/how-walks-are-made.md, remade from what
# the engine writes now and measured as they are drawn (tools/walk-pictures.py).
pictures: all
	@tools/readme-pictures.sh $(BUILD)

# The tests' own canaries (tests/canary): a process that misbehaves on demand,
# and the unit runner built with a list of tests that fail on purpose, both
# with ASan + UBSan. tests/meta checks that the suites catch each failure.
CANARY      := $(BUILD)/san/bin/ff-canary
UNIT_CANARY := $(BUILD)/san/bin/footfall-unit-canary
CANARIES    := $(CANARY) $(UNIT_CANARY)
CANARY_CFLAGS = -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(WARN) $(CFLAGS) $(SAN_FLAGS)
$(CANARY): tests/canary/ff_canary.c
	@mkdir -p $(dir $@)
	$(CC) $(CANARY_CFLAGS) -o $@ $<
$(UNIT_CANARY): tests/unit/runner.c tests/canary/canary_tests.c tests/unit/ff_test.h \
                tests/canary/canary_list.h
	@mkdir -p $(dir $@)
	$(CC) $(CANARY_CFLAGS) -Itests/unit -Itests/canary -DFF_TEST_LIST='"canary_list.h"' \
	    -o $@ tests/unit/runner.c tests/canary/canary_tests.c

# Fuzz targets (tests/fuzz/fuzz_*.c). Built with the ordinary compiler and
# tests/fuzz/replay.c as main, each replays its committed corpus: a test like
# any other (tests/run runs the sanitizer build, and the plain one under
# valgrind). Built with clang's libFuzzer, `make fuzz` runs each for
# FUZZ_SECONDS, bounded in input size and memory.
FUZZ_TARGETS := $(patsubst tests/fuzz/%.c,%,$(sort $(wildcard tests/fuzz/fuzz_*.c)))
FUZZ_REPLAY  := $(foreach t,$(FUZZ_TARGETS),$(BUILD)/bin/$(t) $(BUILD)/san/bin/$(t))
FUZZ_LIB_SRC := $(ENGINE_SRC) $(filter-out proto/ff_client.c,$(PROTO_SRC))
$(BUILD)/bin/fuzz_%: $(call obj,tests/fuzz/fuzz_%.c tests/fuzz/replay.c) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)
$(BUILD)/san/bin/fuzz_%: $(call san_obj,tests/fuzz/fuzz_%.c tests/fuzz/replay.c) $(SAN_FARM_LIB) $(SAN_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(SAN_FLAGS) -o $@ $^ $(LDLIBS)

FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 60
FUZZ_MAX_LEN ?= 65536
FUZZ_RSS_MB  ?= 2048
FUZZ_BUILD   := $(BUILD)/fuzz
FUZZ_CFLAGS  := -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(WARN) -O1 -g \
                -fno-omit-frame-pointer -Iengine -Iengine/writers -Iproto -I$(BUILD)/gen -MMD -MP
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all
$(FUZZ_BUILD)/obj/%.o: %.c | $(GEN_H)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_SAN) -fsanitize=fuzzer-no-link -c $< -o $@
$(FUZZ_BUILD)/fuzz_%: $(FUZZ_BUILD)/obj/tests/fuzz/fuzz_%.o $(patsubst %.c,$(FUZZ_BUILD)/obj/%.o,$(FUZZ_LIB_SRC))
	$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer -o $@ $^ $(LDLIBS)
# keep the objects: they are intermediate files to make, and rebuilt each time otherwise
.PRECIOUS: $(BUILD)/obj/tests/fuzz/%.o $(BUILD)/san/tests/fuzz/%.o $(FUZZ_BUILD)/obj/%.o
FUZZ_BINS := $(patsubst %,$(FUZZ_BUILD)/%,$(FUZZ_TARGETS))

fuzz: $(FUZZ_BINS)
	@tools/fuzz.sh --build $(FUZZ_BUILD) --seconds $(FUZZ_SECONDS) --max-len $(FUZZ_MAX_LEN) \
	    --rss-mb $(FUZZ_RSS_MB) $(FUZZ_TARGETS)

# The reliability figures (tools/reliability.sh, docs/reliability.md): the
# fault, load and malformed-traffic suites at full scale, each fuzz target
# for FUZZ_SECONDS, merged into a table and $(BUILD)/reliability.json.
reliability: deps
	@$(MAKE) --no-print-directory all $(SAN_PROGRAMS) $(FUZZ_BINS)
	@tools/reliability.sh --build $(BUILD) --scale full --fuzz-seconds $(FUZZ_SECONDS)

# The README's reliability figures from the last full run (never pasted):
# a full-scale build/reliability.json with no problems, kept as
# docs/reliability.json, which tests/meta checks the README against.
reliability-readme:
	@/usr/bin/python3 tools/reliability_report.py --readme README.md \
	    --report $(BUILD)/reliability.json --keep docs/reliability.json

# The benchmarks and their peers (nanoflann; the farm's raw ZeroMQ echo) are
# built only here.
BENCH_SRC := $(sort $(wildcard bench/*.c))
BENCH_CXX := $(sort $(wildcard bench/*.cpp))
BENCH     := $(BUILD)/bin/footfall-bench
$(BUILD)/obj/bench/%.o: bench/%.cpp
	@mkdir -p $(dir $@)
	$(CXX) -std=c++14 -O3 -g -Wall -Wextra -Werror -Iengine -c $< -o $@
$(BENCH): $(call obj,$(BENCH_SRC)) $(patsubst %.cpp,$(BUILD)/obj/%.o,$(BENCH_CXX)) $(FARM_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) -O2 -g -o $@ $^ $(LDLIBS)

BENCH_FLAGS ?=
bench: deps
	@$(MAKE) --no-print-directory $(BENCH)
	@mkdir -p $(BUILD)/bench
	$(BENCH) --json $(BUILD)/bench/engine.json --farm-json $(BUILD)/bench/farm.json $(BENCH_FLAGS)

install: all
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib $(DESTDIR)$(PREFIX)/include/footfall
	install -m 755 $(CLI) $(wildcard $(BROKER) $(WORKER)) $(DESTDIR)$(PREFIX)/bin/
	install -m 644 $(LIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 644 engine/*.h engine/writers/*.h $(DESTDIR)$(PREFIX)/include/footfall/

FORMAT_FILES = $(shell git ls-files '*.c' '*.h' '*.cpp' 2>/dev/null)
format:
	clang-format -i $(FORMAT_FILES)
format-check:
	@clang-format --dry-run --Werror $(FORMAT_FILES) && echo "format: clean"

docs: $(CLI)
	tools/cli-reference.sh $(CLI) > docs/cli.md.tmp && mv docs/cli.md.tmp docs/cli.md

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
