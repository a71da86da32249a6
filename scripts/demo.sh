#!/usr/bin/env bash
# The main job on the shipped model and example: register P to Q with the image, print T,
# write the aligned clouds, then score the estimate against the example's ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
B=./target/release/imlove
E=examples/synthetic-room
mkdir -p out
echo "T (T·P ≈ Q) for $E:"
$B register "$E/P.ply" "$E/Q.ply" "$E/I.png" --output out/demo-aligned.ply
echo
echo "against $E/gt.txt:"
$B -q eval --dataset pairs --root examples --output out/demo-eval
echo "aligned clouds (P moved, Q; coloured by predicted overlap): out/demo-aligned.ply"
