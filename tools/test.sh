#!/usr/bin/env bash
# Runs every test: sets up the machine if needed (tools/setup.sh), then the whole pytest suite.
# Extra arguments go to pytest, e.g. `tools/test.sh -k protocol`.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
exec .venv/bin/python -m pytest "$@"
