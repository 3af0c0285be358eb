# Two commands, each doing its own setup in .venv (only Python 3.11 and make needed):
#   make run    set up, then start the browser course (ARGS="--no-browser --port 8091" passes options)
#   make test   set up, then lint and run the whole test suite
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test bench lint format clean

$(BIN)/.installed: pyproject.toml
	@echo "Setting up $(VENV): the first time this downloads viser, pinocchio and OpenCV (a few minutes)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(BIN)/.installed
	$(BIN)/vservo serve $(ARGS)

test: $(BIN)/.installed
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m pytest -q -n 2 --dist loadfile  # two workers: the browser test beside the rest

bench: $(BIN)/.installed
	$(BIN)/vservo bench

format: $(BIN)/.installed
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
