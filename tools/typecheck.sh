#!/usr/bin/env bash
# mypy over the package as it installs: the repository root is the package `ltlswarm`, so
# mypy reads it through a link named ltlswarm (inside .venv, never committed) and checks
# each layer as ltlswarm.<layer>. Extra arguments go to mypy.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p .venv/typing
ln -sfn "$PWD" .venv/typing/ltlswarm
MYPYPATH="$PWD/.venv/typing" exec .venv/bin/python -m mypy --config-file pyproject.toml \
  --cache-dir .venv/mypy-cache \
  -p ltlswarm.protocols -p ltlswarm.planners -p ltlswarm.drivers -p ltlswarm.actors \
  -p ltlswarm.tools "$@"
