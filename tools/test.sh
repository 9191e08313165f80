#!/usr/bin/env bash
# Installs everything (tools/bootstrap.sh) and runs the whole test suite: lint, types, then
# pytest (the layer contract, tests/test_layering.py, is part of it).
# Extra arguments go to pytest, e.g. `bash tools/test.sh -m "not slow"` to skip end-to-end tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/bootstrap.sh
.venv/bin/python -m ruff check __init__.py actors protocols drivers planners tools tests
bash tools/typecheck.sh
# Two workers (pytest-xdist; LTLSWARM_TEST_WORKERS to change); the end-to-end tests keep to
# one of them (tests/conftest.py). pytest exits 5 when it collects nothing; that is a
# failure here, never a pass.
.venv/bin/python -m pytest -q -p no:cacheprovider -n "${LTLSWARM_TEST_WORKERS:-2}" \
  --dist loadgroup "$@"
