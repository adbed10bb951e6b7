# Two entry points; each creates .venv and installs the project (pinned) on first use.
#   make study   run the full study (snakemake --cores 2, config/config.yaml)
#   make test    lint + unit tests + the quick preset of the real pipeline end to end

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CORES  ?= 2

.PHONY: study test quick audit bench clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m compileall -q src   # bytecode for the library, read by every job
	touch $(STAMP)

study: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES)

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/snakemake --lint
	$(PY) -m pytest

quick: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) --configfile config/config.yaml config/quick.yaml

audit: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) audit

bench: $(STAMP)
	$(PY) -m g2p.bench --json
	$(PY) -m g2p.bench --learn --json

clean:
	rm -rf results logs .snakemake
