# Two commands do everything on a fresh Debian/Ubuntu machine with Python 3.11:
#   make reproduce   set up, run the full reproduction on the embedded default corpus, build the report
#   make test        set up, run the test suite
VENV ?= .venv
CORES ?= 2
SNAKEMAKE = $(VENV)/bin/snakemake

.PHONY: setup reproduce report test lint format

setup:
	tools/setup.sh

reproduce: setup
	$(SNAKEMAKE) --workflow-profile profiles/default --cores $(CORES)
	$(SNAKEMAKE) --workflow-profile profiles/default --cores $(CORES) --report report.html
	@echo "report: $(CURDIR)/report.html"

report:
	$(SNAKEMAKE) --cores $(CORES) --report report.html

test:
	tools/setup.sh envs/apt-slurm.txt
	$(VENV)/bin/python -m pytest -ra

lint:
	$(SNAKEMAKE) --lint
	$(VENV)/bin/snakefmt --check Snakefile workflow/rules
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format:
	$(VENV)/bin/snakefmt Snakefile workflow/rules
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .
