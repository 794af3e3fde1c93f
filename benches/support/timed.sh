# Shared by the search benchmark scripts (sourced, not run). Builds the release binary, makes
# the scratch directory `out` (removed on exit) and defines `timed` and `read_search`.
nice -n 10 cargo build --release --bin lowerbound >&2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# Runs a command under /usr/bin/time with its output in "$out"/stdout and "$out"/stderr; sets
# `wall`, `cpu` (user + system) and `peak` (MiB).
timed() {
  /usr/bin/time -f "%e %U %S %M" -o "$out/time" "$@" >"$out/stdout" 2>"$out/stderr" || true
  read -r wall user sys kb <"$out/time"
  cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { printf "%.2f", u + s }')
  peak=$(( kb / 1024 ))
}

# After `timed lowerbound search-adversary ...`: sets `nodes` (robot nodes) and `answer`
# (adversary wins, robot wins or undecided) from its output, `?` when it printed neither.
read_search() {
  nodes=$(grep -o 'robot nodes [0-9]*' "$out/stdout" | head -1 | grep -o '[0-9]*$' || echo "?")
  answer=$(grep -o 'adversary wins\|robot wins\|undecided' "$out/stdout" | head -1 || echo "?")
}
