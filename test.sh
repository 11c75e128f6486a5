#!/usr/bin/env bash
# Set up (when needed) and run the whole test suite: lint, types, unit/closed-loop/node/graph.
#   ./test.sh [pytest args]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"
./scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
echo "[test] ruff check"
ruff check src tests scripts benchmarks
echo "[test] ruff format --check"
ruff format --check src tests scripts benchmarks
echo "[test] mypy --strict (every module of the packages, pyproject.toml)"
mypy
echo "[test] the benchmark tables in docs/ against their JSON"
python benchmarks/render_docs.py --check
echo "[test] pytest"
python -m pytest "$@"
