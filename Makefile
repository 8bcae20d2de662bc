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
