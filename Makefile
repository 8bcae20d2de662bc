# The two commands of the README. Both install missing Debian packages first (scripts/deps).
.PHONY: render test deps bench ir-figures

# Render the embedded default scene (the Cornell box) to cornell-box.exr + cornell-box.png.
render: deps
	cargo run --release --quiet -- render $(ARGS)

# Run every test (release mode: the tests render): the library's, then the C API's and the Python
# module's.
test: deps
	cargo test --release
	$(MAKE) --no-print-directory test-c test-python

# The C API (capi/): builds libradiant.so/.a; its tests compile and run the C test program under
# AddressSanitizer (bitwise against the library) and the C example. It is built in one cargo
# invocation with the Python module's crate, and with the feature maturin builds that one with:
# one invocation resolves one set of features for the crates they share, the Python module's
# (numpy and PyO3 turn on features of libc, num-traits, rustc-hash) include the C API's, so
# radiant is compiled once for both and `pip install` below finds it built. Then capi/header/
# checks that the header is what cbindgen generates, in an invocation of its own (as a
# dev-dependency of the C API, cbindgen changed the features of serde and others, and radiant was
# compiled once more), unoptimised: it parses one file, and cbindgen's crates built at -O3 took
# 118 s against 48 s.
.PHONY: test-c test-python
EMBEDDING_CRATES := -p radiant-capi -p radiant-python --features radiant-python/extension-module
test-c: deps
	cargo build --release $(EMBEDDING_CRATES) --lib --tests
	cargo test --release $(EMBEDDING_CRATES)
	cargo test --profile dev -p radiant-capi-header

# The Python module (python/), installed as the README says into a venv under target/, where
# pip also puts pytest and numpy; then pytest (python/tests/: bitwise against the library, the
# example, the stubs, Ctrl-C).
VENV := target/venv
test-python: deps $(VENV)/.ready
	$(VENV)/bin/pip install --quiet ./python
	$(VENV)/bin/python -m pytest -q python/tests

$(VENV)/.ready:
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet pytest numpy
	touch $@

# Ray throughput of the Embree wrapper.
bench: deps
	cargo bench --bench rays

deps:
	@scripts/deps

# Convergence report of the Cornell box (docs/convergence/): error against render time per method.
# Methods are INTEGRATOR:SAMPLER; the first is the baseline of the ratios. The reference is
# rendered by `radiant reference` only when missing (64x64: small enough to keep in git);
# `make converge-reference` resumes or extends it to CONVERGE_REF_SPP.
CONVERGE_METHODS ?= ir:sobol path:sobol path:halton path:random
CONVERGE_BUDGET ?= 20
CONVERGE_RES ?= 64x64
CONVERGE_REF_SPP ?= 32768
CONVERGE_DIR := docs/convergence
CONVERGE_REF := $(CONVERGE_DIR)/cornell-box-$(CONVERGE_RES)-reference.exr
.PHONY: converge-report converge-reference

converge-report: deps $(CONVERGE_REF)
	cargo run --release --quiet -- converge cornell-box --reference $(CONVERGE_REF) \
		$(foreach m,$(CONVERGE_METHODS),--method $(m)) --budget $(CONVERGE_BUDGET) \
		--out $(CONVERGE_DIR) --progress plain --regenerate-with "make converge-report"

$(CONVERGE_REF):
	cargo run --release --quiet -- reference cornell-box --spp $(CONVERGE_REF_SPP) --chunk 8192 \
		--resolution $(CONVERGE_RES) -o $@ --progress plain

converge-reference: deps
	cargo run --release --quiet -- reference cornell-box --spp $(CONVERGE_REF_SPP) --chunk 8192 \
		--resolution $(CONVERGE_RES) -o $(CONVERGE_REF) --progress plain

# The talk's picture pair (bounded only vs bounded + residual rays) and where the residual rays
# went, into docs/instant-radiosity/ (about a minute).
IR_FIGURE_PASSES ?= 32
ir-figures: deps
	cargo build --release --quiet
	cd docs/instant-radiosity && ../../target/release/radiant render --integrator ir-clamped --sampler sobol --passes $(IR_FIGURE_PASSES) --progress none -o ../../target/ir-clamped.exr && mv ../../target/ir-clamped.png ir-clamped.png
	cd docs/instant-radiosity && ../../target/release/radiant render --integrator ir --sampler sobol --passes $(IR_FIGURE_PASSES) --residual-map residual-rays.png --progress none -o ../../target/ir.exr && mv ../../target/ir.png ir.png

# Issue 4's equal-time test: instant radiosity against the path tracer with each sampler on the
# Cornell box at 256x256, 32 s each (snapshots at 1, 2, 4, 8, 16, 32 s), against a path-traced
# reference (rendered by `radiant reference` when missing: slow, about 10 minutes idle).
EQUAL_TIME_DIR := docs/instant-radiosity/equal-time
EQUAL_TIME_REF := docs/instant-radiosity/cornell-box-256x256-reference.exr
EQUAL_TIME_METHODS ?= ir:sobol path:sobol path:halton path:lattice path:random
.PHONY: ir-equal-time
ir-equal-time: deps $(EQUAL_TIME_REF)
	cargo run --release --quiet -- converge cornell-box --reference $(EQUAL_TIME_REF) \
		$(foreach m,$(EQUAL_TIME_METHODS),--method $(m)) --budget 32 --checkpoints 6 --seed 1 \
		--out $(EQUAL_TIME_DIR) --progress plain --regenerate-with "make ir-equal-time"

$(EQUAL_TIME_REF):
	cargo run --release --quiet -- reference cornell-box --spp 8192 --chunk 2048 \
		--resolution 256x256 -o $@ --progress plain

# Issue 10's suite: ir against path at equal time (snapshots 1..32 s) on every kind of material,
# against a long path-traced reference per scene (rendered when missing: slow), into
# docs/instant-radiosity/suite/ (README.md table, per-scene plots and side-by-side pictures).
SUITE_SCENES ?= cornell-box cornell-specular cornell-glossy stiff/light-near-wall glossy-floor light-through-glass
SUITE_RES ?= 64x64
SUITE_REF_SPP ?= 16384
SUITE_BUDGET ?= 32
.PHONY: ir-suite
ir-suite: deps
	cargo build --release --quiet
	scripts/ir-suite docs/instant-radiosity/suite $(SUITE_RES) $(SUITE_REF_SPP) $(SUITE_BUDGET) $(SUITE_SCENES)

# Issue 11's peer check (not a test): radiant's ir and path against Mitsuba 3's path tracer at
# equal time (2 and 8 s, 2 threads) on the Cornell box (256²) and cornell-specular (128²), against
# a cached Mitsuba reference; report in target/peer/peer-mitsuba.md. Installs libllvm19 and a
# Mitsuba venv under target/peer/ on first use. See docs/performance.md, "Peer check against
# Mitsuba 3". PEER_ARGS passes flags, e.g. PEER_ARGS="cornell-box@64x64 --budget 1".
PEER_ARGS ?=
.PHONY: peer
peer: deps
	cargo build --release --quiet
	scripts/peer-mitsuba $(PEER_ARGS)
