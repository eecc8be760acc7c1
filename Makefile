# attainment-lite: `make book` builds the book, `make test` runs every test.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
MATHJAX_VERSION := 3.2.2
MATHJAX := _vendor/mathjax
# Committed data sets (data/<name>.parquet + .provenance.json), see attainment_lite/datasets.py.
DATASETS := sweep400 sweep2000 dense4096 slices effects emulators measured

.PHONY: all venv book test bench vendor browser clean data data-sample-image model

all: test

# The virtual environment, installed from the pinned requirements.
venv: $(STAMP)
$(STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps -e .
	touch $@

# MathJax served from the book itself, so pages render math without a network.
vendor: $(MATHJAX)/tex-chtml.js
$(MATHJAX)/tex-chtml.js:
	@command -v npm >/dev/null || { echo "npm is needed to vendor MathJax (apt-get install npm)"; exit 1; }
	rm -rf _build/vendor && mkdir -p _build/vendor $(MATHJAX)
	npm install --silent --no-audit --no-fund --prefix _build/vendor mathjax@$(MATHJAX_VERSION)
	cd _build/vendor/node_modules/mathjax/es5 && cp -r tex-chtml.js input output ui a11y adaptors $(CURDIR)/$(MATHJAX)/

# Headless Chromium for the browser test of the built pages (Debian package).
browser:
	@command -v chromium >/dev/null || { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; }

# The whole book: every chapter executed at full size by papermill in the order of _toc.yml
# (the scorecard reads the chapters before it), then the HTML from the executed notebooks;
# fails on any cell error or Sphinx warning. A chapter whose inputs (its source, the package,
# data/, the pins, what it reads) are unchanged since its last run is reused, and an unchanged
# book is not rebuilt. `make book CHAPTER=mapping` re-executes one; `make book ALL=1` all.
book: venv vendor
	$(BIN)/python -m attainment_lite.booktools.build $(if $(CHAPTER),--chapter $(CHAPTER)) $(if $(ALL),--all)

# Unit tests, then every chapter of _toc.yml via papermill at CI sizes, then the
# HTML book from those notebooks, then every page in headless Chromium.
test: venv vendor browser
	$(BIN)/python -m pytest

# Benchmarks (not part of the tests): tables printed, figures in _build/bench/*.json.
bench: venv
	$(BIN)/python -m benchmarks

# Regenerate every committed data set, or one with `make data-<name>`; and the sample picture
# of the physical domain that the README's `predict` reads (its truth in its sidecar).
data: venv data-sample-image
	$(BIN)/python -m attainment_lite.cli data $(DATASETS)
data-sample-image: venv
	$(BIN)/python -m attainment_lite.cli render --ice 1 --angle 13.5 --seed 3 --out data/sample_ramp.png --force
data-%: venv
	$(BIN)/python -m attainment_lite.cli data $*

# Retrain the committed Beta-VAE (data/vae.pt + sidecar) by attainment_lite.pretrained.RECIPE;
# about 25 minutes on one CPU thread, rendering its 8000 images first.
model: venv
	$(BIN)/python -m attainment_lite.cli model

clean:
	rm -rf _build
