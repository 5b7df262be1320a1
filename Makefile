# partfit - a plain Makefile (GNU make).
#
#   make            build/libpartfit.a, build/libpartfit.so, build/partfit
#   make test       every unit test, the core compiled with emcc -Werror, the wasm and page tests
#   make asan       the tests under AddressSanitizer (+LeakSanitizer), in build/asan/
#   make ubsan      the tests under UndefinedBehaviorSanitizer, in build/ubsan/
#   make bench      benchmark figures, one "name value" a line, also in build/bench.txt
#   make fuzz       libFuzzer harnesses (clang-14), FUZZ_SECONDS each
#   make wasm       the core as WebAssembly into build/wasm/ (make web: the demo page in build/web/)
#   make serve      the demo page on http://127.0.0.1:$(PORT)/ (PORT=8080)
#   make install    PREFIX=/usr/local DESTDIR=  (header, both libraries, partfit.pc, the tool,
#                   the default model in PREFIX/share/partfit)
#   make deps       installs the Debian packages the build and tests need, if missing
#   make clean
#
# The core (src/*.c) is C11 + libm only; everything that needs libsvm, OpenCV or
# CMocka lives in src/train/, src/cli/ and tests/.

VERSION   := 0.1.0
SOVERSION := 0

PREFIX  ?= /usr/local
DESTDIR ?=
BUILD   ?= build

CC      ?= cc
CXX     ?= c++
EMCC    ?= emcc
CLANG   ?= clang-14
# Debian's emscripten needs its node modules on NODE_PATH ("Cannot find module 'acorn'").
export NODE_PATH ?= /usr/share/nodejs

WARNINGS := -Wall -Wextra -Wshadow -Wvla -Wstrict-prototypes -Wmissing-prototypes \
            -Wpointer-arith -Wcast-qual -Wundef
# -ffp-contract=off: no FMA contraction, so exact-mode SVM sums match libsvm bit for bit.
OPT      ?= -O3 -g
SANITIZE ?=
BASE_CFLAGS := -std=c11 -ffp-contract=off -fno-math-errno $(OPT) $(SANITIZE) -Iinclude -Isrc
CORE_CFLAGS := $(BASE_CFLAGS) $(WARNINGS) -fPIC -fvisibility=hidden -DPF_BUILDING_LIBRARY
APP_CFLAGS  := $(BASE_CFLAGS) $(WARNINGS) -D_POSIX_C_SOURCE=200809L
CXXFLAGS_APP := -std=c++17 $(OPT) $(SANITIZE) -Iinclude -Isrc -Wall -Wextra \
                $(shell pkg-config --cflags opencv4 2>/dev/null)
LDFLAGS  ?=
OPENCV_LIBS := -lopencv_imgcodecs -lopencv_imgproc -lopencv_core
SVM_LIBS    := -lsvm
TEST_LIBS   := -lcmocka

CORE_SRC  := $(sort $(wildcard src/*.c))
TRAIN_SRC := $(sort $(wildcard src/train/*.c))
CLI_SRC   := $(sort $(wildcard src/cli/*.c))
CLI_CXX   := $(sort $(wildcard src/cli/*.cpp))
TEST_SRC  := $(sort $(wildcard tests/test_*.c))
BENCH_SRC := $(sort $(wildcard tests/bench/bench_*.c))
BENCH_CXX := $(sort $(wildcard tests/bench/*.cpp))
FUZZ_SRC  := $(sort $(wildcard tests/fuzz/fuzz_*.c))
HEADERS   := include/partfit.h $(wildcard src/*.h src/train/*.h src/cli/*.h tests/*.h tests/bench/*.h tests/eval/*.h)

CORE_OBJ  := $(CORE_SRC:%.c=$(BUILD)/obj/%.o)
TRAIN_OBJ := $(TRAIN_SRC:%.c=$(BUILD)/obj/%.o)
CLI_OBJ   := $(CLI_SRC:%.c=$(BUILD)/obj/%.o) $(CLI_CXX:%.cpp=$(BUILD)/obj/%.o)
CLI_MAIN  := $(BUILD)/obj/src/cli/main.o
EVAL_CXX  := $(sort $(wildcard tests/eval/*.cpp))
EVALS     := $(EVAL_CXX:tests/eval/%.cpp=$(BUILD)/eval/%)
BENCH_CXX_OBJ := $(BENCH_CXX:%.cpp=$(BUILD)/obj/%.o)
TESTS     := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
BENCHES   := $(BENCH_SRC:tests/bench/%.c=$(BUILD)/bench/%)
FUZZERS   := $(FUZZ_SRC:tests/fuzz/%.c=$(BUILD)/fuzz/%)

STATIC := $(BUILD)/libpartfit.a
SHARED := $(BUILD)/libpartfit.so.$(VERSION)
SONAME := libpartfit.so.$(SOVERSION)
TRAINLIB := $(BUILD)/libpartfit_train.a
CLILIB := $(BUILD)/libpartfit_cli.a
TOOL   := $(BUILD)/partfit
PCFILE := $(BUILD)/partfit.pc

.PHONY: all lib test check-tests wasm-check web-test asan ubsan bench fuzz wasm web install uninstall deps clean demo eval serve
.DEFAULT_GOAL := all

all: $(STATIC) $(BUILD)/libpartfit.so $(TOOL) $(PCFILE)

lib: $(STATIC) $(BUILD)/libpartfit.so

$(BUILD)/obj/src/%.o: src/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) -c $< -o $@

# Training code and the CLI are applications of the library, not part of it.
$(BUILD)/obj/src/train/%.o: src/train/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(APP_CFLAGS) -c $< -o $@

$(BUILD)/obj/src/cli/%.o: src/cli/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(APP_CFLAGS) -c $< -o $@

# The tool looks for its default model where make install puts it, and partfit.pc names the
# prefix: both are remade when PREFIX changes (the stamp is rewritten only then).
PREFIX_STAMP := $(BUILD)/prefix.txt
$(PREFIX_STAMP): FORCE
	@mkdir -p $(dir $@)
	@echo '$(PREFIX)' | cmp -s - $@ || echo '$(PREFIX)' > $@
$(BUILD)/obj/src/cli/cmd_detect.o: $(PREFIX_STAMP)
$(BUILD)/obj/src/cli/cmd_detect.o: APP_CFLAGS += -DPF_DATADIR=\"$(PREFIX)/share/partfit\"
.PHONY: FORCE

$(BUILD)/obj/%.o: %.cpp $(HEADERS)
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_APP) -c $< -o $@

$(STATIC): $(CORE_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(SHARED): $(CORE_OBJ)
	$(CC) -shared -Wl,-soname,$(SONAME) $(SANITIZE) -o $@ $^ -lm -lpthread

$(BUILD)/libpartfit.so: $(SHARED)
	ln -sf libpartfit.so.$(VERSION) $(BUILD)/$(SONAME)
	ln -sf libpartfit.so.$(VERSION) $@

$(TRAINLIB): $(TRAIN_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

# The tool's pieces other than main(), for the evaluation programs to reuse.
$(CLILIB): $(filter-out $(CLI_MAIN),$(CLI_OBJ))
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(TOOL): $(CLI_MAIN) $(CLILIB) $(TRAINLIB) $(STATIC)
	$(CXX) $(SANITIZE) $(LDFLAGS) -o $@ $(CLI_MAIN) $(CLILIB) $(TRAINLIB) $(STATIC) $(OPENCV_LIBS) $(SVM_LIBS) -lm -lpthread

$(PCFILE): Makefile $(PREFIX_STAMP)
	@mkdir -p $(dir $@)
	printf '%s\n' 'prefix=$(PREFIX)' 'exec_prefix=$${prefix}' 'libdir=$${exec_prefix}/lib' \
	  'includedir=$${prefix}/include' '' 'Name: partfit' \
	  'Description: find objects in images by their parts (corners, shape models, exact search)' \
	  'Version: $(VERSION)' 'Libs: -L$${libdir} -lpartfit' 'Libs.private: -lm -lpthread' \
	  'Cflags: -I$${includedir}' > $@

# ---- tests --------------------------------------------------------------------------------

$(BUILD)/tests/%: tests/%.c $(TRAINLIB) $(STATIC) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(APP_CFLAGS) -Wno-missing-prototypes -o $@ $< $(TRAINLIB) $(STATIC) $(TEST_LIBS) $(SVM_LIBS) -lm -lpthread

check-tests: $(TESTS) $(TOOL)
	@fail=0; for t in $(TESTS); do \
	  echo "== $$t"; PARTFIT_TOOL=$(TOOL) $$t || { echo "FAILED: $$t"; fail=1; }; \
	done; \
	if [ -d tests/cli ]; then for t in tests/cli/*.sh; do \
	  echo "== $$t"; PARTFIT_TOOL=$(TOOL) PARTFIT_OPT="$(OPT)" PARTFIT_SANITIZE="$(SANITIZE)" \
	    sh $$t || { echo "FAILED: $$t"; fail=1; }; \
	done; fi; \
	exit $$fail

# The core must compile with Emscripten unchanged, warnings as errors.
wasm-check:
	@mkdir -p $(BUILD)/wasm-check
	@for f in $(CORE_SRC); do \
	  $(EMCC) -std=c11 -O2 -msimd128 -ffp-contract=off $(WARNINGS) -Werror -Iinclude -Isrc \
	    -DPF_BUILDING_LIBRARY -c $$f -o $(BUILD)/wasm-check/$$(basename $$f .c).o || exit 1; \
	done; echo "wasm-check: $(words $(CORE_SRC)) core files compile with emcc -Werror"

# The core and wasm/glue.c as one modular script + .wasm pair; wasm/partfit.js (the JS API)
# is appended to Emscripten's output. (wasm-check holds the core to -Werror.)
WASM_OUT := $(BUILD)/wasm/partfit.js
WASM_MT_OUT := $(BUILD)/wasm/partfit-mt.js
WASM_EXPORTS := _malloc,_free,_pf_version,_pf_status_str,_pf_detector_load_buffer,_pf_detector_free,_pf_detections_free
# The threaded build's pool: workers made at load, each a detection thread besides the caller's.
WASM_POOL ?= 3
WASM_FLAGS = -std=c11 -O3 -msimd128 -ffp-contract=off -fno-math-errno $(WARNINGS) -Iinclude -Isrc \
  -sMODULARIZE=1 -sEXPORT_NAME=createPartfitModule -sALLOW_MEMORY_GROWTH=1 \
  -sENVIRONMENT=web,worker,node -sEXPORTED_FUNCTIONS=$(WASM_EXPORTS) \
  -sEXPORTED_RUNTIME_METHODS=UTF8ToString,wasmMemory --extern-post-js wasm/partfit.js

wasm: $(WASM_OUT) $(WASM_MT_OUT)

$(WASM_OUT): $(CORE_SRC) $(wildcard wasm/*.c) wasm/partfit.js $(HEADERS)
	@mkdir -p $(dir $@)
	$(EMCC) $(WASM_FLAGS) $(CORE_SRC) $(wildcard wasm/*.c) -o $@

# The same with WebAssembly threads (partfit-mt.js, .wasm and .worker.js): the pyramid's levels
# on the pool's workers. It needs shared memory: Node, or a page served cross-origin isolated
# (make serve is); the page falls back to partfit.js elsewhere. Memory growth with threads
# slows JS's reads of the heap a little (Emscripten's warning), not the core.
$(WASM_MT_OUT): $(CORE_SRC) $(wildcard wasm/*.c) wasm/partfit.js $(HEADERS)
	@mkdir -p $(dir $@)
	$(EMCC) $(WASM_FLAGS) -pthread -sPTHREAD_POOL_SIZE=$(WASM_POOL) -DPFW_THREAD_POOL=$(WASM_POOL) \
	  -Wno-pthreads-mem-growth $(CORE_SRC) $(wildcard wasm/*.c) -o $@

# The demo page in $(BUILD)/web: web/'s page, the module, the detector and example pictures
# (synthetic scenes, and OpenCV's blox.jpg when opencv-doc is installed). make serve serves it.
WEB_DIR   := $(BUILD)/web
WEB_MODEL ?= models/cube.pfd
BLOX_JPG  := /usr/share/doc/opencv-doc/examples/data/blox.jpg
PORT      ?= 8080

web: $(WEB_DIR)/index.html

$(WEB_DIR)/index.html: $(wildcard web/*) $(WASM_OUT) $(WASM_MT_OUT) $(TOOL) $(wildcard $(WEB_MODEL))
	@mkdir -p $(WEB_DIR)/examples
	cp web/style.css web/app.js web/worker.js $(WASM_OUT) $(BUILD)/wasm/partfit.wasm $(WEB_DIR)/
	cp $(WASM_MT_OUT) $(BUILD)/wasm/partfit-mt.wasm $(BUILD)/wasm/partfit-mt.worker.js $(WEB_DIR)/
	$(TOOL) synth --n 3 --seed $(DEMO_SEED) --out $(WEB_DIR)/examples > /dev/null
	if [ -f $(WEB_MODEL) ]; then cp $(WEB_MODEL) $(WEB_DIR)/cube.pfd; fi
	if [ -f $(BLOX_JPG) ]; then cp $(BLOX_JPG) $(WEB_DIR)/examples/; \
	elif [ -f $(BLOX_JPG).gz ]; then zcat $(BLOX_JPG).gz > $(WEB_DIR)/examples/blox.jpg; fi
	cp web/index.html $@

serve: $(WEB_DIR)/index.html
	node web/serve.js $(WEB_DIR) $(PORT)

# The module under Node (same detections as natively, flat memory) and the page in Chromium.
web-test: $(WEB_DIR)/index.html $(TOOL)
	sh tests/web/run.sh $(BUILD)

test: check-tests wasm-check web-test

asan:
	$(MAKE) BUILD=build/asan OPT="-O1 -g -fno-omit-frame-pointer" \
	  SANITIZE="-fsanitize=address,undefined -fno-sanitize-recover=undefined" check-tests

ubsan:
	$(MAKE) BUILD=build/ubsan OPT="-O1 -g" \
	  SANITIZE="-fsanitize=undefined -fno-sanitize-recover=undefined" check-tests

# ---- benchmarks ---------------------------------------------------------------------------

$(BUILD)/bench/%: tests/bench/%.c tests/bench/bench.h $(BENCH_CXX_OBJ) $(TRAINLIB) $(STATIC) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CXX) -x c -std=c11 $(APP_CFLAGS) -Wno-missing-prototypes -c $< -o $@.o
	$(CXX) $(SANITIZE) -o $@ $@.o $(BENCH_CXX_OBJ) $(TRAINLIB) $(STATIC) $(OPENCV_LIBS) $(SVM_LIBS) -lm -lpthread

bench: $(BENCHES) $(TOOL) $(WEB_DIR)/index.html
	@rm -f $(BUILD)/bench.txt
	@for b in $(BENCHES); do $$b | tee -a $(BUILD)/bench.txt || exit 1; done
	@sh tests/web/run.sh $(BUILD) bench | tee -a $(BUILD)/bench.txt
	@echo "(written to $(BUILD)/bench.txt)"

# ---- the demo ------------------------------------------------------------------------------

DEMO := $(BUILD)/demo
DEMO_SEED ?= 23
BLOX := /usr/share/doc/opencv-doc/examples/data/blox.jpg

# Renders an example scene and detects cubes in it, then in OpenCV's blox.jpg (a real photo of
# wooden blocks from Debian's opencv-doc, extracted here, not committed).
demo:
	$(MAKE) deps
	$(MAKE) all
	@mkdir -p $(DEMO)
	$(TOOL) synth --n 1 --seed $(DEMO_SEED) --out $(DEMO) >/dev/null
	$(TOOL) detect --json --overlay $(DEMO)/scene_overlay.png --heatmap $(DEMO)/scene_heatmap.png \
	  $(DEMO)/scene_00000.png | tee $(DEMO)/scene.json
	@if [ -f $(BLOX) ]; then cp $(BLOX) $(DEMO)/blox.jpg; \
	 elif [ -f $(BLOX).gz ]; then zcat $(BLOX).gz > $(DEMO)/blox.jpg; \
	 else echo "demo: $(BLOX) not found (Debian's opencv-doc)"; exit 1; fi
	$(TOOL) detect --json --min-size 0.1 --overlay $(DEMO)/blox_overlay.png \
	  --heatmap $(DEMO)/blox_heatmap.png $(DEMO)/blox.jpg | tee $(DEMO)/blox.json
	@echo "demo: overlays, heatmaps and JSON in $(DEMO)/"

# ---- the default models (minutes; not part of make test) ------------------------------------

# The corner SVM: libsvm on the real photos 1-20 and 150 synthetic scenes (seeds 1000-1149),
# cubes scaled to 80 px; then reduced sets of 300 vectors (the model) and 30 (its cascade
# prefilter). The shape models are learnt by EM (see the README, "Shape models").
MODEL_WORK := $(BUILD)/models
corner-models: $(TOOL)
	@mkdir -p $(MODEL_WORK)
	$(TOOL) train-corners --data $(REAL_DATA):1-20 --synth 150 --rounds 0 --C 10 --gamma 5 \
	  --max-examples 3000 --out $(MODEL_WORK)/corner-full.model
	$(TOOL) reduce-svm --model $(MODEL_WORK)/corner-full.model --vectors 300 --out models/corner.model
	$(TOOL) reduce-svm --model $(MODEL_WORK)/corner-full.model --vectors 30 --out models/corner-prefilter.model

# The part-type SVM of the candidates (README, "Part types"): libsvm on the corners among the
# 60 strongest peaks of 600 rendered scenes (seeds 400000-400599, used nowhere else), typed by
# the cube model's points. A few minutes; needs the corner SVM's bundle to find the peaks.
types: $(TOOL)
	$(TOOL) train-types --model models/cube.pfd --synth 600 --out models/types.model

bundle: $(TOOL)
	$(TOOL) bundle --corner-svm models/corner.model --prefilter models/corner-prefilter.model \
	  --prefilter-threshold -0.5 --threshold 10 --shape models/cube3d.shape \
	  --types models/types.model --type-margin 0.5 --out models/cube.pfd

# The default bundle with a re-ranker of each level's 60 strongest peaks (README, "The
# re-ranker"), trained on 150 rendered scenes (seeds 300000-300149, used nowhere else). About a
# minute; the bundle is 36 MB, so it is built here, not shipped. make eval evaluates it too.
RERANK_BUNDLE := $(MODEL_WORK)/cube-rerank.pfd
reranker: $(TOOL)
	@mkdir -p $(MODEL_WORK)
	$(TOOL) train-reranker --model models/cube.pfd --synth 150 --out $(MODEL_WORK)/rerank.model
	$(TOOL) bundle --corner-svm models/corner.model --prefilter models/corner-prefilter.model \
	  --prefilter-threshold -0.5 --threshold 12 --shape models/cube3d.shape \
	  --types models/types.model --type-margin 0.5 \
	  --reranker $(MODEL_WORK)/rerank.model --rerank-offset 0.7 --out $(RERANK_BUNDLE)

.PHONY: corner-models types bundle reranker

# ---- shape models --------------------------------------------------------------------------

# Remakes the default shape models (README, "Shape models") from 1500 synthetic scenes and the
# real photos 1-20 (REAL_DATA, below; 21-40 stay for evaluation). make test does not need it.
.PHONY: models
models: $(TOOL)
	$(TOOL) train-shape --data $(REAL_DATA):1-20 --synth 1500 --seed 1 --dim 2 --out models/cube2d.shape
	$(TOOL) train-shape --data $(REAL_DATA):1-20 --synth 1500 --seed 1 --dim 3 --out models/cube3d.shape

# ---- evaluation (a benchmark, not a test) --------------------------------------------------

# The real photos live beside the repository in the development setup; eval skips them if absent.
REAL_DATA ?= ../shared/data/real-rubik-dev/truth.json
EVAL_REAL := $(if $(wildcard $(REAL_DATA)),--real $(REAL_DATA):21-40,)

$(BUILD)/eval/%: tests/eval/%.cpp $(CLILIB) $(TRAINLIB) $(STATIC) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_APP) -o $@ $< $(CLILIB) $(TRAINLIB) $(STATIC) $(OPENCV_LIBS) $(SVM_LIBS) -lm -lpthread

eval: $(EVALS)
	@rm -f $(BUILD)/eval.txt
	$(BUILD)/eval/eval_corners $(EVAL_REAL) | tee -a $(BUILD)/eval.txt
	$(BUILD)/eval/eval_detect $(EVAL_REAL) | tee -a $(BUILD)/eval.txt
	$(BUILD)/eval/eval_levels $(EVAL_REAL) | tee -a $(BUILD)/eval.txt
	$(BUILD)/eval/eval_track | tee -a $(BUILD)/eval.txt
	@if [ -f $(RERANK_BUNDLE) ]; then \
	  $(BUILD)/eval/eval_detect --model $(RERANK_BUNDLE) --name rerank $(EVAL_REAL) | tee -a $(BUILD)/eval.txt; \
	else echo "(no $(RERANK_BUNDLE): make reranker, then make eval, evaluates the re-ranker too)"; fi
	@echo "(written to $(BUILD)/eval.txt)"

# ---- fuzzing ------------------------------------------------------------------------------

FUZZ_SECONDS ?= 60
FUZZ_FLAGS := -std=c11 -O1 -g -Iinclude -Isrc -ffp-contract=off -fsanitize=fuzzer,address,undefined \
              -fno-sanitize-recover=undefined

$(BUILD)/fuzz/%: tests/fuzz/%.c $(CORE_SRC) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CLANG) $(FUZZ_FLAGS) -o $@ $< $(CORE_SRC) -lm

fuzz: $(FUZZERS)
	@for f in $(FUZZERS); do \
	  name=$$(basename $$f); corpus=$(BUILD)/fuzz/corpus-$$name; mkdir -p $$corpus; \
	  echo "== $$name for $(FUZZ_SECONDS) s"; \
	  $$f -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -artifact_prefix=$(BUILD)/fuzz/ \
	    $$corpus tests/fuzz/seeds/$${name#fuzz_} \
	    || exit 1; \
	done

# ---- install ------------------------------------------------------------------------------

install: all
	install -d $(DESTDIR)$(PREFIX)/include $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/bin
	install -m 644 include/partfit.h $(DESTDIR)$(PREFIX)/include/
	install -m 644 $(STATIC) $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(SHARED) $(DESTDIR)$(PREFIX)/lib/
	ln -sf libpartfit.so.$(VERSION) $(DESTDIR)$(PREFIX)/lib/$(SONAME)
	ln -sf libpartfit.so.$(VERSION) $(DESTDIR)$(PREFIX)/lib/libpartfit.so
	install -m 644 $(PCFILE) $(DESTDIR)$(PREFIX)/lib/pkgconfig/
	install -m 755 $(TOOL) $(DESTDIR)$(PREFIX)/bin/
	install -d $(DESTDIR)$(PREFIX)/share/partfit
	install -m 644 models/cube.pfd $(DESTDIR)$(PREFIX)/share/partfit/

uninstall:
	rm -f $(DESTDIR)$(PREFIX)/include/partfit.h $(DESTDIR)$(PREFIX)/lib/libpartfit.* \
	  $(DESTDIR)$(PREFIX)/lib/pkgconfig/partfit.pc $(DESTDIR)$(PREFIX)/bin/partfit \
	  $(DESTDIR)$(PREFIX)/share/partfit/cube.pfd

# ---- Debian packages ----------------------------------------------------------------------

DEB_PACKAGES := build-essential pkg-config libsvm-dev libsvm-tools libopencv-dev libcmocka-dev \
                emscripten clang-14 libclang-rt-14-dev opencv-doc chromium
# Node and npm count as present when their commands are (another distribution's nodejs may
# bring npm with it and conflict with Debian's npm package).
DEB_COMMANDS := node:nodejs npm:npm

deps:
	@missing=$$(for p in $(DEB_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done; \
	  for cp in $(DEB_COMMANDS); do command -v $${cp%%:*} >/dev/null 2>&1 || echo $${cp#*:}; done); \
	if [ -n "$$missing" ]; then \
	  echo "deps: installing$$(echo $$missing | sed 's/^/ /')"; \
	  sudo=; [ "$$(id -u)" = 0 ] || sudo=sudo; \
	  $$sudo apt-get update -q && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -q $$missing; \
	else echo "deps: all present"; fi

clean:
	rm -rf build
