#!/usr/bin/env bash
# Registers a list of pairs in parallel and resumably. LIST has one pair a line:
#   NAME P.ply Q.ply IMAGE
# Each result goes to OUT/NAME.txt (T·P ≈ Q, 4 lines of 4 numbers), written to a temporary file
# and renamed, so a pair is either done or redone; failures go to OUT/NAME.err and are retried
# on the next run. At the end OUT/registration.log collects every T in the 3DMatch .log layout
# ("k k+1 N" then the 4 rows, one block a pair, in LIST order).
# Usage: scripts/batch_register.sh LIST OUT [JOBS] [-- extra register flags]
set -euo pipefail
LIST=$1; OUT=$2; JOBS=${3:-1}
shift $(( $# >= 3 ? 3 : 2 )); [ "${1:-}" = "--" ] && shift
B=${IMLOVE_BIN:-$(cd "$(dirname "$0")/.." && pwd)/target/release/imlove}
mkdir -p "$OUT"
export B OUT
export EXTRA="$*"
one() {
  name=$1; p=$2; q=$3; img=$4
  [ -s "$OUT/$name.txt" ] && return 0
  if "$B" -q register "$p" "$q" "$img" $EXTRA > "$OUT/.$name.tmp" 2> "$OUT/$name.err"; then
    mv "$OUT/.$name.tmp" "$OUT/$name.txt"; rm -f "$OUT/$name.err"
  else
    rm -f "$OUT/.$name.tmp"; echo "failed: $name ($(head -c 300 "$OUT/$name.err"))" >&2
  fi
}
export -f one
grep -v '^\s*\(#\|$\)' "$LIST" | xargs -P "$JOBS" -L 1 bash -c 'one "$@"' _ || true
total=$(grep -cv '^\s*\(#\|$\)' "$LIST")
k=0; : > "$OUT/.registration.log"
while read -r name _; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  if [ -s "$OUT/$name.txt" ]; then
    echo "$k $((k + 1)) $total" >> "$OUT/.registration.log"; cat "$OUT/$name.txt" >> "$OUT/.registration.log"
  fi
  k=$((k + 1))
done < "$LIST"
mv "$OUT/.registration.log" "$OUT/registration.log"
done_n=$(ls "$OUT" | grep -c '\.txt$' || true)
echo "$done_n of $total pairs registered; log: $OUT/registration.log" >&2
[ "$done_n" -eq "$total" ]
