#!/usr/bin/env bash
# One-time set-up on a fresh machine: a Python virtual environment (.venv) with the training and
# export package (python/, with PyTorch and the ONNX Runtime wheel the CLI loads), and the
# release build of the `imlove` binary.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e "python[test]"
cargo build --release --locked -q
echo "setup done: target/release/imlove, .venv (ONNX Runtime $(.venv/bin/python -c 'import onnxruntime; print(onnxruntime.__version__)'))" >&2
