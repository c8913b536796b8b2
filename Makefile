# pets-usd: the two commands a new user runs are `make demo` and `make test`.
PYTHON ?= python3
PIP ?= $(PYTHON) -m pip
DEMO_OUT ?= out/demo

.PHONY: install demo samples test bench bench-cycles-venv schema

install:
	@if command -v apt-get >/dev/null 2>&1 && ! ldconfig -p 2>/dev/null | grep -q libLLVM.so.19; then \
		apt-get install -y -q libllvm19 >/dev/null 2>&1 || (apt-get update -q >/dev/null && apt-get install -y -q libllvm19 >/dev/null) || \
		{ echo "make install: apt-get could not install libllvm19 (Mitsuba's llvm_ad_rgb needs it; without it every 'auto' render is scalar_rgb)" >&2; exit 1; }; \
	fi
	$(PIP) install -q torch==2.13.0
	$(PIP) install -q -e ".[dev,fast,denoise]"

demo: install
	$(PYTHON) -m pets_usd.cli demo -o $(DEMO_OUT) --force

# samples/ as tests/test_samples.py regenerates it (the demo's defaults, one torch thread) + the contact sheet
samples: install
	$(PYTHON) scripts/make_samples.py samples

test: install
	$(PYTHON) -m pytest -q -p no:cacheprovider

bench:
	$(PYTHON) benchmarks/bench_authoring.py
	$(PYTHON) benchmarks/bench_generate.py
	$(PYTHON) benchmarks/bench_long_shot.py
	$(PYTHON) benchmarks/bench_render.py
	$(PYTHON) benchmarks/bench_model.py
	$(PYTHON) benchmarks/bench_synth.py
	$(PYTHON) benchmarks/bench_scale.py

# Blender Cycles for benchmarks/bench_render.py, in its own venv (bpy 5.0.1 pins numpy < 2).
bench-cycles-venv:
	test -x .venv-blender/bin/python || $(PYTHON) -m venv .venv-blender
	.venv-blender/bin/pip install -q bpy==5.0.1

schema:
	$(PYTHON) -m pets_usd.usd.plugins.generate_schema
