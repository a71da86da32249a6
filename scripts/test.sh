#!/usr/bin/env bash
# Every check: formatting, clippy (no warnings, no function over 100 lines) and ruff, then the Rust
# suite (unit, integration, parity against the exported graphs) and the Python suites (index
# rules, export parity, a tiny training run; pyimlove against the CLI). Needs scripts/setup.sh
# first; the real-data tests read ../shared/data (see README, "Data").
set -euo pipefail
cd "$(dirname "$0")/.."
export IMLOVE_BIN="$PWD/target/release/imlove"
cargo fmt --check
cargo clippy --workspace --all-targets --release --locked -- -D warnings -W clippy::too_many_lines
.venv/bin/python -m ruff check python
cargo test --release --locked
# the patched akaze's own unit tests (third_party/akaze/PATCHED.md)
cargo test --release --locked -p akaze --lib
# parity of every other shipped model with a fixture (the default model's ran above; `imlove
# doctor` names it)
DEFAULT=$(./target/release/imlove doctor 2>/dev/null | sed -n 's/^model: \([^ ]*\) .*/\1/p')
for m in models/*/parity; do
  [ "$(dirname "$m")" = "models/$DEFAULT" ] && continue
  IMLOVE_PARITY_MODEL=$(dirname "$m") cargo test --release --locked --test parity
done
.venv/bin/python -m pytest -q python/tests python/pyimlove/tests
