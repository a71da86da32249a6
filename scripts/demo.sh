#!/usr/bin/env bash
# The main job on the shipped model and example: register P to Q with the image (network estimate
# refined by ICP), print T, write the aligned clouds, then score the network alone and with ICP
# against the example's ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
B=./target/release/imlove
E=examples/synthetic-room
mkdir -p out
echo "T (T·P ≈ Q) for $E, network estimate refined by ICP:"
$B register "$E/P.ply" "$E/Q.ply" "$E/I.png" --refine icp --output out/demo-aligned.ply
echo
echo "against $E/gt.txt (the network alone, then with --refine icp):"
rm -rf out/demo-eval out/demo-eval-icp
$B -q eval --dataset pairs --root examples --output out/demo-eval >/dev/null
$B -q eval --dataset pairs --root examples --refine icp --output out/demo-eval-icp >/dev/null
$B eval --compare out/demo-eval out/demo-eval-icp
echo "aligned clouds (P moved, Q; coloured by predicted overlap): out/demo-aligned.ply"
