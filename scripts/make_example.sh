#!/usr/bin/env bash
# Makes the shipped example pair examples/synthetic-room/ (P.ply, Q.ply, I.png, gt.txt) from the
# project's own synthetic generator: a 640x480 room, seed 3, frames 0 / 50 / 100 (30 degrees apart).
set -euo pipefail
cd "$(dirname "$0")/.."
B=./target/release/imlove
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
$B -q synth --out "$TMP/seq" --seed 3 --frames 101
$B -q make-triplets --root "$TMP/seq" --out "$TMP/t" --gap 100 --stride 100
mkdir -p examples/synthetic-room
cp "$TMP"/t/000000_000050_000100/{P.ply,Q.ply,I.png,gt.txt} examples/synthetic-room/
python3 -c "import json;m=json.load(open('$TMP/t/000000_000050_000100/meta.json'));print('overlap ratio P %.2f Q %.2f'%(m['overlap']['p'],m['overlap']['q']))"
