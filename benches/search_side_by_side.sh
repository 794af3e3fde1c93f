#!/usr/bin/env bash
# `lowerbound search-adversary` side by side with the C reference search
# (spec/verify-grid/search76/s76.c, compiled outside the repository with
# `gcc -O2 -march=native -o s76 s76.c`): for each case the reference, then lowerbound with one
# and with two threads, one right after the other, each under `/usr/bin/time`. Prints one
# markdown row per case: answer, robot nodes, CPU seconds (user + system) / wall seconds and
# peak memory of each run, and the CPU and wall speed-ups against the reference. Also prints
# the load average before and after, since the machine should be quiet for the wall figures.
#
#   bash benches/search_side_by_side.sh REFERENCE_BINARY [R,W,A,B ...]
#   bash benches/search_side_by_side.sh ./s76 4,7,7,6 5,5,8,7 5,6,2251,2000
#
# Without cases it runs the three of issue 11 (4x7 at 7/6, 5x5 at 8/7, 5x6 at 2251/2000; the
# reference needs about half an hour for the last). `--no-reference` in place of the binary
# runs lowerbound alone. MEMORY_MB (default 2048) is the memo bound passed to lowerbound.
set -euo pipefail
if [[ $# -lt 1 ]]; then
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
reference=$1
shift
if [[ "$reference" != "--no-reference" ]]; then
  reference=$(realpath "$reference")
  [[ -x "$reference" ]] || { echo "not an executable: $reference" >&2; exit 2; }
fi
cases=("$@")
[[ ${#cases[@]} -gt 0 ]] || cases=(4,7,7,6 5,5,8,7 5,6,2251,2000)
memory=${MEMORY_MB:-2048}
cd "$(dirname "$0")/.."
source benches/support/timed.sh
lb=target/release/lowerbound

echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| box, ratio | answer | reference: robot nodes, CPU / wall, MiB | lowerbound 1 thread: robot nodes, CPU / wall, MiB | lowerbound 2 threads: robot nodes, CPU / wall, MiB | speed-up, 1 thread CPU | speed-up, 2 threads wall |"
echo "|---|---|---|---|---|---|---|"
for case in "${cases[@]}"; do
  IFS=, read -r rows cols num den <<<"$case"
  ref_cell="not run"
  ref_cpu="" ref_wall=""
  if [[ "$reference" != "--no-reference" ]]; then
    timed "$reference" "$rows" "$cols" "$num" "$den" 1
    nodes=$(grep -o 'rnodes=[0-9]*' "$out/stdout" | grep -o '[0-9]*$' | tail -1 || true)
    ref_cell="${nodes:-?}, $cpu s / $wall s, $peak"
    ref_cpu=$cpu ref_wall=$wall
  fi
  cells=()
  for threads in 1 2; do
    timed "$lb" search-adversary --box "${rows}x${cols}" --ratio "$num/$den" \
      --threads "$threads" --memory-mb "$memory"
    read_search
    cells+=("$nodes, $cpu s / $wall s, $peak")
    [[ $threads == 1 ]] && one_cpu=$cpu
    [[ $threads == 2 ]] && two_wall=$wall
  done
  ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (a == "" || b <= 0) print "-"; else printf "%.1fx", a / b }'; }
  echo "| ${rows}x${cols}, $num/$den | $answer | $ref_cell | ${cells[0]} | ${cells[1]} | $(ratio "$ref_cpu" "$one_cpu") | $(ratio "$ref_wall" "$two_wall") |"
done
echo
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
