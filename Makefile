# The two commands of the README. Both install missing Debian packages first (scripts/deps).
.PHONY: render test deps bench

# Render the embedded default scene (the Cornell box) to cornell-box.exr + cornell-box.png.
render: deps
	cargo run --release --quiet -- render $(ARGS)

# Run every test (release mode: the tests render).
test: deps
	cargo test --release

# Ray throughput of the Embree wrapper.
bench: deps
	cargo bench --bench rays

deps:
	@scripts/deps

# Convergence report of the Cornell box (docs/convergence/): error against render time per method.
# Methods are INTEGRATOR:SAMPLER; the first is the baseline of the ratios. The reference is
# rendered by `radiant reference` only when missing (64x64: small enough to keep in git);
# `make converge-reference` resumes or extends it to CONVERGE_REF_SPP.
CONVERGE_METHODS ?= path:sobol path:halton path:random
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
