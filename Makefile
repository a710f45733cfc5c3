# eecl_lite: `make book` builds the book, `make test` runs the tests (each sets itself up first).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# The authors' robosuite 1.4.0 cannot share a venv with 1.5.2: the paper's own setting has its own.
AUTHORS_VENV := .venv-authors
AUTHORS_PY := $(AUTHORS_VENV)/bin/python
PROFILE ?= quick
# The chapters' own default profile is what the book shows (the study's for every results
# chapter, the quick one for the others); only another PROFILE than quick is injected (and shown).
BOOK_PARAMS := $(if $(filter quick,$(PROFILE)),,-p profile $(PROFILE))
# Chapters: MyST notebooks in book/chapters; executed copies go to book/*.ipynb (not committed).
# book/chapters/ablation.md is one notebook executed once per EECL knob, each run a page.
ABLATIONS := 10_ablation_threshold 11_ablation_scale 12_ablation_decay
knob_10_ablation_threshold := threshold
knob_11_ablation_scale := max_exploration_reward
knob_12_ablation_decay := reward_decay
title_10_ablation_threshold := the novelty threshold ε
title_11_ablation_scale := the exploration-reward scale r_max
title_12_ablation_decay := the reward decay γ_e
CHAPTERS := $(sort $(filter-out ablation,$(basename $(notdir $(wildcard book/chapters/*.md)))) $(ABLATIONS))
EXECUTED := $(addprefix book/,$(addsuffix .ipynb,$(CHAPTERS)))
SMOKE := $(addprefix book/_smoke/,$(addsuffix .ipynb,$(CHAPTERS)))
# Every module of the package, its rooms (methods/, tasks/, report/) too: a chapter is stale when one changes.
PACKAGE := $(wildcard eecl_lite/*.py eecl_lite/*/*.py)
MATHJAX := /usr/share/javascript/mathjax
export MUJOCO_GL ?= egl
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: setup setup-authors sweep-paper status-paper pause-paper final-eval replays exploration system-deps test test-slow book notebooks reproduce sweep status pause bench parity screenshots clean help
.DELETE_ON_ERROR:

help:
	@echo "make book       build the book into _build/html from the committed results (sets up first)"
	@echo "make test       unit tests + every chapter under nbval with the smoke profile"
	@echo "make reproduce  train what data/runs lacks of PROFILE (default quick), then re-run every chapter (FRESH=1: into an empty store)"
	@echo "make sweep      train every run of PROFILE (default quick), resumable; e.g. make sweep PROFILE=study (RESTART=1: retrain runs whose checkpoints are gone)"
	@echo "make status     every run of PROFILE: done / running (step, steps/s, time left) / paused / failed"
	@echo "make pause      stop every run of PROFILE at its next checkpoint and pack it into <run>/resume.pt (commit it; make sweep resumes, on any machine of the CPU type)"
	@echo "make setup-authors  robosuite 1.4.0's own venv (.venv-authors), for the paper's setting"
	@echo "make sweep-paper    train the paper's setting's runs into data/authors (resumable; status-paper, pause-paper)"
	@echo "make final-eval     finished runs' final policies on 100 fixed initial states (inference only)"
	@echo "make replays        the study's mechanism replays into data/replays (resumable)"
	@echo "make exploration    the exploratory runs (TD3+RND, TD3 with noise 0.2) into data/exploration (resumable)"
	@echo "make test-slow      the slow tests (marked slow) on real robosuite"
	@echo "make bench      the performance benchmarks (benchmarks/*.py), CSVs into benchmarks/results"
	@echo "make parity     our TD3 against Stable-Baselines3's on Pendulum-v1 and Lift"
	@echo "make screenshots  headless-Chromium screenshots of the built pages into _build/screenshots"

# -- environment ----------------------------------------------------------------------
setup: system-deps $(VENV)/.installed

$(VENV)/.installed: pyproject.toml constraints.txt | system-deps
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -c constraints.txt -e ".[book,test,bench,ray]"
	touch $@

# robosuite 1.4.0 with mujoco 3.3.7 and numpy < 2, the package itself (editable, its other
# dependencies pinned alike) and pytest; the sweep trains the authors' setting with this interpreter.
setup-authors: $(AUTHORS_VENV)/.installed

$(AUTHORS_VENV)/.installed: pyproject.toml constraints-authors.txt | system-deps
	$(PYTHON) -m venv $(AUTHORS_VENV)
	$(AUTHORS_VENV)/bin/pip install --quiet --upgrade pip
	$(AUTHORS_VENV)/bin/pip install --quiet -r constraints-authors.txt
	$(AUTHORS_VENV)/bin/pip install --quiet --no-deps -e .
	touch $@

# Debian packages: venv for the environments, MathJax served from the build (math renders offline)
# and MuJoCo's CPU renderer.
system-deps:
	@missing=""; \
	$(PYTHON) -c "import ensurepip" 2>/dev/null || missing="$$missing python3-venv"; \
	[ -f $(MATHJAX)/MathJax.js ] || missing="$$missing libjs-mathjax"; \
	[ -e /usr/lib/x86_64-linux-gnu/libOSMesa.so.8 ] || [ -e /usr/lib/aarch64-linux-gnu/libOSMesa.so.8 ] || missing="$$missing libosmesa6 libegl1 libgl1-mesa-dri"; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then echo "installing Debian packages:$$missing"; apt-get install -y -qq $$missing >/dev/null || { apt-get update -qq >/dev/null && apt-get install -y -qq $$missing >/dev/null; }; \
	  else echo "please install the Debian packages:$$missing (sudo apt-get install$$missing)"; fi; \
	fi

# -- tests ----------------------------------------------------------------------------
# Unit tests, then every chapter with the smoke profile: papermill executes it (training tiny runs
# into data/smoke), then nbval runs it again and checks the cells marked NBVAL_CHECK_OUTPUT
# against that first execution, so those outputs must come from the store unchanged.
# The tests and the smoke chapters keep their checkpoints inside this clone, never beside a sweep's.
test: export EECL_LITE_CHECKPOINTS ?= $(CURDIR)/data/smoke/.checkpoints
test: setup setup-authors
	$(VENV)/bin/ruff check --no-cache eecl_lite tests benchmarks
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q tests
	$(AUTHORS_PY) -m pytest -q -p no:cacheprovider tests/test_authors_setting.py
	$(MAKE) --no-print-directory smoke-notebooks
	$(PY) -m pytest -q -p no:cacheprovider --nbval-lax --nbval-current-env -o addopts="" $(SMOKE)

test-slow: export EECL_LITE_CHECKPOINTS ?= $(CURDIR)/data/smoke/.checkpoints
test-slow: setup
	$(PY) -m pytest -q -m slow tests

smoke-notebooks: $(SMOKE)

book/_smoke/%.ipynb: book/chapters/%.md $(PACKAGE)
	@mkdir -p book/_smoke
	$(VENV)/bin/jupytext --quiet --to ipynb -o $@.src.ipynb $<
	$(VENV)/bin/papermill --no-progress-bar --log-level WARNING -k python3 -p profile smoke $@.src.ipynb $@
	@rm -f $@.src.ipynb

# The ablation pages: the one notebook, its title set and its knob injected (papermill's idiom).
define ablation_rules
book/_smoke/$(1).ipynb: book/chapters/ablation.md $(PACKAGE)
	@mkdir -p book/_smoke
	sed 's/KNOB_TITLE/$$(title_$(1))/' $$< > $$@.src.md
	$$(VENV)/bin/jupytext --quiet --to ipynb -o $$@.src.ipynb $$@.src.md
	$$(VENV)/bin/papermill --no-progress-bar --log-level WARNING -k python3 -p profile smoke -p knob $$(knob_$(1)) $$@.src.ipynb $$@
	@rm -f $$@.src.ipynb $$@.src.md
book/$(1).ipynb: book/chapters/ablation.md $(PACKAGE) $$(wildcard data/runs/*/result.json)
	sed 's/KNOB_TITLE/$$(title_$(1))/' $$< > $$@.src.md
	$$(VENV)/bin/jupytext --quiet --to ipynb -o $$@.src.ipynb $$@.src.md
	$$(VENV)/bin/papermill --no-progress-bar --log-level WARNING -k python3 $$(BOOK_PARAMS) -p knob $$(knob_$(1)) $$@.src.ipynb $$@
	$$(PY) book/tag_injected.py $$@
	@rm -f $$@.src.ipynb $$@.src.md
endef
$(foreach a,$(ABLATIONS),$(eval $(call ablation_rules,$(a))))

# -- the book -------------------------------------------------------------------------
book: setup notebooks _build/.mathjax
	@rm -rf _build/html  # a renamed or removed chapter's old page would linger; Sphinx rewrites every page from its cache
	$(VENV)/bin/jupyter-book build . -n -W --keep-going --builder html
	@cp -r _build/.mathjax/mathjax _build/html/_static/
	$(PY) book/check_html.py _build/html
	@echo "book: file://$(CURDIR)/_build/html/index.html"

notebooks: $(EXECUTED)

# An executed chapter is stale when its source, the package or the store's finished runs change.
book/%.ipynb: book/chapters/%.md $(PACKAGE) $(wildcard data/runs/*/result.json)
	$(VENV)/bin/jupytext --quiet --to ipynb -o $@.src.ipynb $<
	$(VENV)/bin/papermill --no-progress-bar --log-level WARNING -k python3 $(BOOK_PARAMS) $@.src.ipynb $@
	$(PY) book/tag_injected.py $@
	@rm -f $@.src.ipynb

# The study's page reads the committed prefix of unfinished runs too, and every results page
# says how far each unfinished run has logged (report.page_note; the claims page's table of runs).
$(addprefix book/,$(addsuffix .ipynb,06_comparison 04_paper_vs_code 15_reproducing 07_claims $(ABLATIONS))): $(wildcard data/runs/*/evals.csv)
# The paper's-setting page reads its own store, finished runs and unfinished ones alike; the
# intro's answer reads both stores, and the study's post-hoc rows and mechanism figure the final
# policies' evaluations and the mechanism replays.
book/09_paper_setting.ipynb book/01_intro.ipynb: $(wildcard data/authors/*/evals.csv data/authors/*/result.json data/authors/*/final_eval.csv)
# The exploratory page reads its own store's logs, finished or not, and the study's runs' prefixes.
book/13_exploration.ipynb: $(wildcard data/exploration/*/evals.csv data/exploration/*/episodes.csv data/exploration/*/result.json data/runs/*/evals.csv)
book/07_claims.ipynb: $(wildcard data/runs/*/final_eval.csv data/replays/*/evals.csv data/replays/*/q_probe.csv data/replays/*/dead_units.csv data/replays/*/replay.json)
# The reproducing page tables every other chapter's execution time, so it runs after them.
book/15_reproducing.ipynb: $(filter-out book/15_reproducing.ipynb,$(EXECUTED))
# The performance page plots the benchmarks' results.
book/14_performance.ipynb: $(wildcard benchmarks/results/*) benchmarks/targets.py

_build/.mathjax: | setup
	@mkdir -p $@ && rm -rf $@/mathjax && cp -r $(MATHJAX) $@/mathjax

# Re-run every chapter even if its executed copy is up to date; training what the store lacks.
reproduce: setup
ifeq ($(FRESH),1)
	@stamp=$$(date +%Y%m%d-%H%M%S); [ -d data/runs ] && mv data/runs data/runs.before-$$stamp && echo "moved the old store to data/runs.before-$$stamp"; true
endif
	$(PY) -m eecl_lite.experiments $(PROFILE)
	rm -f $(EXECUTED)
	$(MAKE) --no-print-directory book PROFILE=$(PROFILE)

sweep: setup
	$(PY) -m eecl_lite.experiments $(PROFILE) $(if $(filter 1,$(RESTART)),--restart)

status: setup
	@$(PY) -m eecl_lite.experiments $(PROFILE) --status

# The paper's own setting (robosuite 1.4.0): its runs train under $(AUTHORS_PY), one process each.
sweep-paper: setup setup-authors
	$(PY) -m eecl_lite.paper_setting paper $(if $(filter 1,$(RESTART)),--restart)

status-paper: setup
	@$(PY) -m eecl_lite.paper_setting paper --status

pause-paper: setup
	$(PY) -m eecl_lite.paper_setting paper --pause

# The study's mechanism figure: TD3, TD3+EECL and decay-only, seeds 0-2, replayed to 100k with the
# critics' values and dead units logged (data/replays; resumable; queue beside the paper's sweep).
replays: setup
	$(PY) -m eecl_lite.replay --mechanism

# The exploratory comparison (not a test of the paper): TD3+RND and TD3 with exploration noise 0.2,
# seeds 0-2 to 100k, into data/exploration (resumable; queue it beside the paper's sweep).
exploration: setup
	$(PY) -m eecl_lite.experiments study --exploration $(if $(filter 1,$(RESTART)),--restart)

# The final policies of finished runs on 100 fixed initial states (inference only): the study's
# under this venv, the paper's setting's under robosuite 1.4.0's.
final-eval: setup setup-authors
	$(PY) -m eecl_lite.final_eval data/runs
	$(AUTHORS_PY) -m eecl_lite.final_eval data/authors --min-steps 300000

pause: setup
	$(PY) -m eecl_lite.experiments $(PROFILE) --pause

# -- measurements ---------------------------------------------------------------------
bench: setup setup-authors
	$(PY) benchmarks/run_all.py

parity: setup
	$(PY) benchmarks/td3_parity.py

# Headless Chromium screenshots of the built pages (for looking at the book, not for CI).
screenshots:
	@command -v chromium >/dev/null || apt-get install -y -qq chromium >/dev/null
	$(PY) book/screenshots.py

clean:
	rm -rf _build book/*.ipynb book/_smoke data/smoke
