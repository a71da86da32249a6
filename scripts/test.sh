#!/usr/bin/env bash
# Every test: the Rust suite (unit, integration, parity against the exported graphs) and the
# Python suite (index rules, export parity, a tiny training run). Needs scripts/setup.sh first;
# the real-data tests read ../shared/data (see README, "Data").
set -euo pipefail
cd "$(dirname "$0")/.."
export IMLOVE_BIN="$PWD/target/release/imlove"
cargo test --release --locked
.venv/bin/python -m pytest -q python/tests
