#!/usr/bin/env bash
# Records a parity fixture for a model: PyTorch's outputs on one synthetic triplet (made by
# `imlove synth` + `make-triplets`), trimmed to what tests/parity.rs reads, with the triplet's
# P.ply, Q.ply and I.png, into MODEL_DIR/parity/.
# Usage: scripts/parity_fixture.sh CHECKPOINT MODEL_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
CKPT=$(realpath "$1"); MODEL=$2
B=./target/release/imlove
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
$B -q synth --out "$TMP/seq" --seed 7 --frames 101 --width 640 --height 480
$B -q make-triplets --root "$TMP/seq" --out "$TMP/t" --gap 100 --stride 100
T="$TMP/t/000000_000050_000100"
(cd python && ../.venv/bin/python -m imlove.export --checkpoint "$CKPT" --parity-fixture "$T" --fixture-out "$TMP/fx" >/dev/null)
rm -rf "$MODEL/parity"; mkdir -p "$MODEL/parity"
cp "$TMP"/fx/fixture.json "$TMP"/fx/{P,Q}.npy "$TMP"/fx/{P,Q}_*.npy "$TMP"/fx/image.npy "$TMP"/fx/image_u8.npy \
   "$TMP"/fx/fusion.frustum_logits_*.npy "$TMP"/fx/infer.T.npy "$TMP"/fx/infer.*.it*.T.npy \
   "$TMP"/fx/infer.*.stage2_src.npy "$TMP"/fx/infer.*.weights.npy "$TMP"/fx/infer.*.targets.npy "$TMP"/fx/fusion.fused_*.npy "$TMP"/fx/aligned_overlap.*.npy \
   "$MODEL/parity/" 2>/dev/null || true
cp "$T"/P.ply "$T"/Q.ply "$T"/I.png "$MODEL/parity/"
# The triplet path inside fixture.json points at the temporary folder: say what it was instead.
.venv/bin/python - "$MODEL/parity/fixture.json" <<'PY'
import json, sys
p = sys.argv[1]; m = json.load(open(p))
m["triplet"] = "synthetic: imlove synth --seed 7 --frames 101 (640x480), make-triplets --gap 100, triplet 000000_000050_000100"
json.dump(m, open(p, "w"), indent=1)
PY
du -sh "$MODEL/parity"
