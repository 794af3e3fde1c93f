# Shared by the search benchmark scripts (sourced, not run). Builds the release binary, makes
# the scratch directory `out` (removed on exit) and defines `timed`.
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
