#!/usr/bin/env bash
# The main job on the shipped model and example: register P to Q with the image (the default
# pipeline, no refinement), print T, write the aligned clouds and a picture of the result, then
# score the estimate alone and refined by ICP against the example's ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
B=./target/release/imlove
E=examples/synthetic-room
mkdir -p out
echo "T (T·P ≈ Q) for $E:"
$B register "$E/P.ply" "$E/Q.ply" "$E/I.png" --output out/demo-aligned.ply --render out/demo.png
echo
echo "against $E/gt.txt (the default pipeline, then with --refine icp):"
rm -rf out/demo-eval out/demo-eval-icp
$B -q eval --dataset pairs --root examples --output out/demo-eval >/dev/null
$B -q eval --dataset pairs --root examples --refine icp --output out/demo-eval-icp >/dev/null
$B eval --compare out/demo-eval out/demo-eval-icp | head -3
echo "aligned clouds (P moved, Q; coloured by predicted overlap): out/demo-aligned.ply"
echo "picture (before | after): out/demo.png"
