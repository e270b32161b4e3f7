# Two commands do everything on a fresh machine: `make demo` and `make test`.
# Both install what is missing (Debian packages, a virtual environment, the package in editable
# mode with rebuild-on-import) and are quick when nothing changed.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILD_DIR := build/dev
PIP := $(PY) -m pip --disable-pip-version-check -q
DEV_REQUIREMENTS := "scikit-build-core>=0.10" "pybind11>=2.12" "pybind11-stubgen>=2.5" "numpy>=1.24" \
                    cmake ninja pytest tqdm matplotlib ruff torch==2.13.0 "safetensors>=0.4" \
                    nbformat nbclient ipykernel "ray>=2.9" atheris "viser>=1.0,<2" "selenium>=4.10" "pdoc>=15" \
                    example-robot-data pybullet

MOCAP ?= ../shared/data/cmu-mocap
# The subjects the human study holds out whole (chosen before the study was run; none of their trials is trained on).
TEST_SUBJECTS ?= 06,09
# NATIVE=ON builds for this machine's CPU (-march=native): faster, but results then depend on the CPU.
NATIVE ?= OFF

.PHONY: demo suite sphere-study sphere-ablation human-ablation human notebooks test test-sanitize fuzz test-cpp test-python bench docs setup system-deps clean

# The main job: the invisible-sphere experiment, one seed, iterations 0–6 (≈ 2 min), into
# runs/sphere (resumes an interrupted run; delete runs/sphere to start over). Each iteration
# depends only on the ones before it, so these are the first rows of the committed run's seed 0
# (docs/results/sphere/default/seed_0). The committed study is `make sphere-study`.
demo: setup
	$(VENV)/bin/advplan sphere --out runs/sphere --iterations 6 --resume

# The committed sphere results: 3 seeds × 2 placements × 10 iterations (≈ 21 min) → runs/sphere-study.
sphere-study: setup
	$(VENV)/bin/advplan sphere --seeds 3 --placement default --placement lower --out runs/sphere-study --resume

# The committed ablation: the defaults, each without one part and each with one more remedy, default
# placement, 3 seeds (≈ 1.5 h; a finished study's default runs are reused when copied to
# runs/sphere-ablation/0/default).
sphere-ablation: setup
	$(VENV)/bin/advplan sphere --ablation --seeds 3 --out runs/sphere-ablation --resume

# The suite of scenes nobody tuned on (README, "Scenes nobody tuned on"): 8 scenes × 3 seeds × 6
# iterations → runs/suite (resumes). HALF=tuning or HALF=reporting runs one half.
HALF ?= all
suite: setup
	$(VENV)/bin/advplan suite --half $(HALF) --seeds 3 --out runs/suite --resume

# The committed motion capture results: both goal modes (hand in runs/human, configuration in
# runs/human/configuration), 3 seeds × 10 iterations each → runs/human
# (MOCAP= the CMU database folder; resumes).
human: setup
	$(VENV)/bin/advplan human --data $(MOCAP) --seeds 3 --test-subjects $(TEST_SUBJECTS) --goal both --out runs/human --resume

# The human ablation (docs/human.md): each remedy of the loop added to the defaults, on the
# validation split, 3 seeds × 5 iterations → runs/human-ablation (≈ 75 min).
human-ablation: setup
	$(VENV)/bin/advplan human --ablation --data $(MOCAP) --seeds 3 --test-subjects $(TEST_SUBJECTS) --out runs/human-ablation --resume

# The viewer's test drives Debian's headless Chromium (tools/ensure-system-deps.sh browser).
# Executes every notebook in place, so that each is committed with its outputs.
notebooks: setup
	$(PY) tools/execute-notebooks.py

test: setup
	@tools/ensure-system-deps.sh browser
	$(PY) -m ruff check python tests benchmarks notebooks tools
	cmake --build $(BUILD_DIR) --parallel
	ctest --test-dir $(BUILD_DIR) --output-on-failure
	$(PY) -m pytest -q
	@tools/ensure-system-deps.sh fuzz
	$(PY) tests/fuzz/run.py --smoke

# The core, the extension and the C++ tests under ASan + UBSan, then ctest and pytest (≈ 10 min).
test-sanitize: setup
	tools/test-sanitize.sh

# Every fuzz target to 1 M executions (two at a time) → docs/results/fuzz.json. A target continues
# the campaign its corpus in build/fuzz/work holds while its code is unchanged (tests/fuzz/run.py): a
# target that has 1 M is only replayed. From nothing ≈ 90 min on an idle machine (srdf alone ≈ 80).
fuzz: setup
	@tools/ensure-system-deps.sh fuzz
	$(PY) tests/fuzz/run.py

# The API reference from the docstrings (pdoc; the C++ classes with their stubs' types) → build/api.
docs: setup
	$(PY) tools/api-docs.py build/api

bench: setup
	$(PY) benchmarks/core.py
	$(PY) benchmarks/planners.py
	$(PY) benchmarks/robots.py
	$(PY) benchmarks/neighbour_rules.py
	$(PY) benchmarks/neighbour_rules.py --scene panda_primitives
	$(PY) benchmarks/discriminator.py
	$(PY) benchmarks/builds.py
	$(PY) benchmarks/mocap_database.py --single
	$(PY) benchmarks/stopping.py
	$(PY) benchmarks/memory.py

setup: system-deps $(VENV)/.installed

system-deps:
	@tools/ensure-system-deps.sh

$(VENV)/.requirements: Makefile
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install $(DEV_REQUIREMENTS)
	@touch $@

# Editable install, rebuilt on import, in the same build tree as the C++ tests.
$(VENV)/.installed: $(VENV)/.requirements pyproject.toml CMakeLists.txt $(VENV)/.native-$(NATIVE)
	PATH=$(abspath $(VENV))/bin:$$PATH $(PIP) install --no-build-isolation --no-deps \
	  -Ceditable.rebuild=true -Ceditable.verbose=false -Cbuild-dir=$(BUILD_DIR) \
	  -Ccmake.define.ADVPLAN_BUILD_TESTS=ON -Ccmake.define.ADVPLAN_NATIVE=$(NATIVE) -e .
	@touch $@

# A change of NATIVE reinstalls (the marker names the build the editable install was made with).
$(VENV)/.native-$(NATIVE): $(VENV)/.requirements
	@rm -f $(VENV)/.native-*
	@touch $@

clean:
	rm -rf build $(VENV)
