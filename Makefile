# Two entry points; each creates .venv and installs the project (pinned) on first use.
#   make study   run the full study (snakemake --cores 2, config/config.yaml);
#                make study CONFIG=my.yaml adds an extra config file on top of the default.
#                Resumes by itself after a kill; refuses while another run of the same
#                results root is alive (another preset's root runs beside it).
#   make test    lint + unit tests + the quick preset of the real pipeline end to end

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CORES  ?= 2

.PHONY: study study-slurm test test-slurm test-browser quick audit bench clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) -m compileall -q src   # bytecode for the library, read by every job
	touch $(STAMP)

study: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) $(if $(CONFIG),--configfile config/config.yaml $(CONFIG))

# The full study through SLURM (profiles/slurm), from a login node's tmux or its own job;
# account and partition from SBATCH_ACCOUNT / SBATCH_PARTITION when set.
study-slurm: $(STAMP)
	$(VENV)/bin/snakemake --profile profiles/slurm \
	  $(if $(CONFIG),--configfile config/config.yaml $(CONFIG)) \
	  $(if $(SBATCH_ACCOUNT)$(SBATCH_PARTITION),--default-resources \
	    $(if $(SBATCH_ACCOUNT),slurm_account=$(SBATCH_ACCOUNT)) \
	    $(if $(SBATCH_PARTITION),slurm_partition=$(SBATCH_PARTITION)))

# `snakemake --lint` is one of the tests (tests/test_pipeline.py).
test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest --durations=25

# A real single-node SLURM on 127.0.0.1 (installs the Debian packages if missing, starts
# munged, slurmctld and slurmd by hand, stops them by PID), the tiny preset through
# profiles/slurm, compared with a local run (tests/slurm/run.sh). Needs root.
test-slurm: $(STAMP)
	VENV=$(abspath $(VENV)) bash tests/slurm/run.sh

# The tiny preset's report, with its videos, in Debian's chromium driven by playwright
# (tests/test_report_browser.py; installs the package if missing: root). No browser download.
test-browser: $(STAMP)
	@dpkg-query -W -f='$${Status}' chromium 2>/dev/null | grep -q "ok installed" || { \
	  echo "test-browser: installing chromium"; apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium \
	    >/dev/null; }
	$(PY) -m pytest -m browser tests/test_report_browser.py

quick: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) --configfile config/config.yaml config/quick.yaml

audit: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) audit

bench: $(STAMP)
	$(PY) -m g2p.tools.bench --json
	$(PY) -m g2p.tools.bench --learn --json

clean:
	rm -rf results logs .snakemake
