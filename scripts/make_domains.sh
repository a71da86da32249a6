#!/usr/bin/env bash
# Validation and test splits across domains (git-ignored, under data/), each built only if
# missing: low and very-low overlap pairs of the kitchen, of a second sensor (TUM fr1_rpy), of a
# second scene (the Redwood/Open3D living room) and of synthetic rooms. Overlap ratio: the
# smaller of P's and Q's at 5 cm; the image at gap / 2. Choose on the -val splits only.
#   redkitchen-vlow-val  frames 250-399, gaps 125-145 (every 5), stride 1, overlap 2-20%: 48
#               triplets, overlap 16.5-20.0% (mean 18.5%). No gap of 100-120 in this range goes
#               under 20%, and no gap over 149 fits in it; all 48 have P in 250-266 and Q in
#               385-399, so they are near-duplicates of a few views, not 48 independent pairs.
#   redkitchen-vlow-test is not built: frames 850-999 give no pair under 27% overlap at any gap
#               (100-149, stride 1), and a gap of ~230 does not fit in 150 frames.
#   tum-rpy-low-val, -low-test    frames 0-174 / 175-349 (association order), gaps 40-60
#               (every 5), stride 2, overlap 15-40%: 47 / 55 triplets
#   tum-rpy-vlow-val, -vlow-test  the same ranges and gaps, stride 4, overlap 2-20%: 53 / 51
#   livingroom-val, -test   frames 0-104 / 105-210, gaps 30,60,90, stride 4, any overlap: 35 / 35
#               (overlap 51-92%: the living room has no low-overlap pair at these gaps)
#   synth-low-val, -low-test    rooms of seeds 101 / 102 (300 frames), gaps 80,100,120, stride 8,
#               overlap 15-40%: 59 / 40 triplets
#   synth-vlow-val, -vlow-test  the same rooms, gaps 100-140 (every 10), stride 8, overlap 2-20%:
#               77 / 74 triplets
#   synth-vlow-val2, -vlow-test2, -vlow-test3   more rooms, very low overlap only, as above: seeds
#               104 / 103 / 105 (the next three seeds, taken as they came; 2026-12-24): 80 / 59 / 62
#   synth-vlow-val3, -val4, -val5   three more validation rooms, very low overlap only: seeds
#               106 / 107 / 108 (the next seeds, taken as they came; 2026-12-24): 35 / 30 / 58
# Overlap ranges, means and rotations of each split: docs/formats.md ("The splits").
# Usage: scripts/make_domains.sh [SHARED_DATA_DIR]
# Time: `time bash scripts/make_domains.sh` from nothing took 5 min 25 s on 2 cores (2026-12-18),
# of which the two synthetic rooms (`imlove synth`) about 2 min 50 s; each of the three more rooms
# and its triplets takes about 1 min 12 s (2026-12-24); the three validation rooms 106-108 took
# 8 min 34 s together, beside an `imlove eval` run (2026-12-24).
set -euo pipefail
cd "$(dirname "$0")/.."
S=${1:-../shared/data}
B=./target/release/imlove
mk() { [ -f "data/$2/manifest.json" ] || $B -q make-triplets --root "$1" --out "data/$2" "${@:3}"; }
VLOW=(--overlap 0.02..0.20)
LOW=(--overlap 0.15..0.40)

K=$S/7scenes-redkitchen
mk "$K" redkitchen-vlow-val --frames 250..399 --gap 125,130,135,140,145 --stride 1 "${VLOW[@]}"

T=$S/tum-fr1-rpy-0-349
TG=(--intrinsics tum-fr1 --gap 40,45,50,55,60)
mk "$T" tum-rpy-low-val --frames 0..174 "${TG[@]}" --stride 2 "${LOW[@]}"
mk "$T" tum-rpy-low-test --frames 175..349 "${TG[@]}" --stride 2 "${LOW[@]}"
mk "$T" tum-rpy-vlow-val --frames 0..174 "${TG[@]}" --stride 4 "${VLOW[@]}"
mk "$T" tum-rpy-vlow-test --frames 175..349 "${TG[@]}" --stride 4 "${VLOW[@]}"

L=$S/livingroom1-micro
mk "$L" livingroom-val --frames 0..104 --gap 30,60,90 --stride 4
mk "$L" livingroom-test --frames 105..210 --gap 30,60,90 --stride 4

# Each room's sequence is rendered only while one of its splits is missing.
room() { [ -f "data/synth-seq-$1/scene.json" ] || $B -q synth --out "data/synth-seq-$1" --seed "$1" --frames 300; }
SYNTH_VLOW=(--gap 100,110,120,130,140 --stride 8 "${VLOW[@]}")
for part in val:101 test:102 val2:104 test2:103 test3:105 val3:106 val4:107 val5:108; do
  split=${part%:*} seed=${part#*:}
  seq=data/synth-seq-$seed
  case $split in
    val | test)  # low and very low overlap
      if [ ! -f "data/synth-low-$split/manifest.json" ] || [ ! -f "data/synth-vlow-$split/manifest.json" ]; then room "$seed"; fi
      mk "$seq" "synth-low-$split" --gap 80,100,120 --stride 8 "${LOW[@]}" ;;
    *)  # very low overlap only
      [ -f "data/synth-vlow-$split/manifest.json" ] || room "$seed" ;;
  esac
  mk "$seq" "synth-vlow-$split" "${SYNTH_VLOW[@]}"
done

for d in redkitchen-vlow-val tum-rpy-{low,vlow}-{val,test} livingroom-{val,test} synth-{low,vlow}-{val,test} synth-vlow-{val2,test2,test3,val3,val4,val5}; do
  if [ -f "data/$d/manifest.json" ]; then echo "data/$d/: $(ls "data/$d" | grep -c _) triplets"; fi
done
echo "data/redkitchen-vlow-test/: not built (frames 850-999 have no pair under 27% overlap)"
