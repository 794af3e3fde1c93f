#!/usr/bin/env bash
# `lowerbound search-adversary` of this tree side by side with an earlier lowerbound binary:
# for each case the earlier binary with its memo bound, then this tree's release build with
# its own, one right after the other, each under `/usr/bin/time`, at the same threads. Prints
# one markdown row per case: answer, robot nodes, wall seconds, CPU seconds (user + system)
# and peak memory of each run, and the wall-time and peak-memory ratios. The load average
# before and after is printed too: the machine should be quiet.
#
#   bash benches/search_against_binary.sh EARLIER_BINARY [R,W,A,B ...]
#
# Without cases it runs the two of issue 35: 4 x 8 at 17/15 (the adversary wins) and at 59/52
# (the robot wins). THREADS (default 2), EARLIER_MB (default 10000, the memo bound of the
# recorded 17/15 run) and MEMORY_MB (default 900, so that the whole process stays under
# 1 GB) set the runs.
set -euo pipefail
if [[ $# -lt 1 ]]; then
  sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
earlier=$(realpath "$1")
[[ -x "$earlier" ]] || { echo "not an executable: $earlier" >&2; exit 2; }
shift
cases=("$@")
[[ ${#cases[@]} -gt 0 ]] || cases=(4,8,17,15 4,8,59,52)
threads=${THREADS:-2}
earlier_mb=${EARLIER_MB:-10000}
memory_mb=${MEMORY_MB:-900}
cd "$(dirname "$0")/.."
source benches/support/timed.sh
now=target/release/lowerbound

# Runs one search; sets `cell` (nodes, wall, CPU, peak), `wall`, `peak` (MiB) and `answer`.
run() {
  local bin=$1 box=$2 ratio=$3 mb=$4
  timed "$bin" search-adversary --box "$box" --ratio "$ratio" --threads "$threads" \
    --memory-mb "$mb"
  read_search
  cell="$nodes, $wall s / $cpu s, $peak MiB"
}

echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| box, ratio | answer | earlier (--memory-mb $earlier_mb): robot nodes, wall / CPU, peak | this tree (--memory-mb $memory_mb): robot nodes, wall / CPU, peak | wall, this / earlier | peak, this / earlier |"
echo "|---|---|---|---|---|---|"
for case in "${cases[@]}"; do
  IFS=, read -r rows cols num den <<<"$case"
  run "$earlier" "${rows}x${cols}" "$num/$den" "$earlier_mb"
  before_cell=$cell before_wall=$wall before_peak=$peak before_answer=$answer
  run "$now" "${rows}x${cols}" "$num/$den" "$memory_mb"
  [[ "$answer" == "$before_answer" ]] || answer="DIFFERENT: $before_answer, then $answer"
  ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b <= 0) print "-"; else printf "%.2f", a / b }'; }
  echo "| ${rows}x${cols}, $num/$den | $answer | $before_cell | $cell | $(ratio "$wall" "$before_wall") | $(ratio "$peak" "$before_peak") |"
done
echo
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
