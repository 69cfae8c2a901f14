# make demo: create .venv, install, run the main job on built-in defaults.
# make test: create .venv if needed, install, run the tests.
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test bench paper system-deps clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[all,test]'
	touch $@

system-deps:
	bash scripts/system-deps.sh

demo: system-deps $(STAMP)
	$(VENV)/bin/shapegrasp demo --out $(OUT)

test: system-deps $(STAMP)
	$(PY) -m pytest -q

# The paper's two results (section IV), in simulation: out/paper-sponge, out/paper-ball.
paper: system-deps $(STAMP)
	$(VENV)/bin/shapegrasp simulate --method paper --out $(OUT)/paper-sponge
	$(VENV)/bin/shapegrasp simulate --method paper --object foam-ball --friction 0.1 --misalign 0,0,20 \
	    --target dent:at=30/150/270,depth=10,width=20 --out $(OUT)/paper-ball

# make bench: selection, loop and hand figures, then bench_shaping.py: the fake scene's speed beside
# MuJoCo's and a 9-task subset of the shaping benchmark (the full set: shapegrasp bench --tasks 100 --out DIR).
bench: $(STAMP)
	for f in benchmarks/bench_*.py; do $(PY) $$f || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) build src/*.egg-info
