#!/usr/bin/env bash
# The Python package's tests: a fresh virtual environment (target/python-venv), the package
# built from this workspace as a user installs it (`pip install ./python`; pip fetches maturin
# from the machine's configured index), pytest over python/tests and the tutorial
# docs/tutorial.py — against target/release/coordinator, built here if it is not yet.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p lvcal-coordinator
python3 -m venv --clear target/python-venv
target/python-venv/bin/pip install -q "./python[test]"
target/python-venv/bin/python -m pytest -q python/tests
LVCAL_TUTORIAL_OUT=target/tutorial target/python-venv/bin/python docs/tutorial.py
