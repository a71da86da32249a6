#!/usr/bin/env bash
# One-time set-up on a fresh machine: a Python virtual environment (.venv) with the training and
# export package (python/, with PyTorch and the ONNX Runtime wheel the CLI loads), the release
# build of the `imlove` binary, and the crate's Python package (python/pyimlove, built by maturin
# into the same target/ and installed into .venv as an editable package).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e "python[test]"
cargo build --release --locked -q
VIRTUAL_ENV="$PWD/.venv" .venv/bin/maturin develop --release --locked -q -m python/pyimlove/Cargo.toml >/dev/null
echo "setup done: target/release/imlove, .venv with pyimlove (ONNX Runtime $(.venv/bin/python -c 'import onnxruntime; print(onnxruntime.__version__)'))" >&2
