# Two entry points; each creates .venv and installs the project (pinned) on first use.
#   make study   run the full study (snakemake --cores 2, config/config.yaml);
#                make study CONFIG=my.yaml adds an extra config file on top of the default.
#                Resumes by itself after a kill; refuses while another run of the same
#                results root is alive (another preset's root runs beside it).
#   make test    lint + unit tests + the quick preset of the real pipeline end to end
#   make clean ROOT=results/quick   deletes one preset's results root (and says so); refuses
#                while a run of it is alive, and a directory that is no results root.
#   make clean-all CONFIRM=yes      deletes every preset's results (results/), logs/ and
#                .snakemake/ (Snakemake's records); without CONFIRM=yes it lists them and stops.

VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CORES  ?= 2

.PHONY: study study-slurm test test-slurm test-browser quick audit bench clean clean-all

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

# The target before --configfile, which reads every word after it as a config file.
audit: $(STAMP)
	$(VENV)/bin/snakemake --cores $(CORES) audit $(if $(CONFIG),--configfile config/config.yaml $(CONFIG))

bench: $(STAMP)
	$(PY) -m g2p.tools.bench --json
	$(PY) -m g2p.tools.bench --learn --json

# A results root holds logs/ (every job logs there) or the run lock; the checkout and results/
# itself (every preset's roots) are refused: clean-all deletes those.
clean:
	@if [ -z "$(ROOT)" ]; then \
	  echo "make clean: name the results root to delete, e.g. make clean ROOT=results/quick" \
	    "(make clean-all CONFIRM=yes deletes every preset's results); nothing deleted" >&2; \
	  exit 2; fi
	@root="$(ROOT)"; \
	if [ ! -d "$$root" ]; then \
	  echo "make clean: $$root does not exist; nothing deleted" >&2; exit 2; fi; \
	if [ -e "$$root/Snakefile" ]; then \
	  echo "make clean: $$root is the checkout; nothing deleted" >&2; exit 2; fi; \
	if [ "$$(realpath "$$root")" = "$$(realpath results 2>/dev/null)" ]; then \
	  echo "make clean: $$root holds every preset's results: make clean-all CONFIRM=yes" \
	    "deletes them; nothing deleted" >&2; exit 2; fi; \
	if [ ! -d "$$root/logs" ] && [ ! -e "$$root/.g2p-run.lock" ]; then \
	  echo "make clean: $$root is no results root (no logs/ in it); nothing deleted" >&2; \
	  exit 2; fi; \
	if [ -e "$$root/.g2p-run.lock" ] && ! flock -n "$$root/.g2p-run.lock" true; then \
	  echo "make clean: a run of $$root is in progress" \
	    "($$(cat "$$root/.g2p-run.holder" 2>/dev/null)); nothing deleted" >&2; exit 2; fi; \
	echo "make clean: deleting $$root ($$(du -sh "$$root" | cut -f1))"; \
	rm -rf -- "$$root"

clean-all:
	@size=$$(du -sh results 2>/dev/null | cut -f1); \
	echo "make clean-all: deletes every preset's results, results/ ($${size:-absent})," \
	  "logs/ and .snakemake/ (Snakemake's records of every run)"
	@if [ "$(CONFIRM)" != yes ]; then \
	  echo "make clean-all: nothing deleted; make clean-all CONFIRM=yes deletes them" >&2; \
	  exit 2; fi
	rm -rf results logs .snakemake
