#!/usr/bin/env bash
# The Python kit's checks, as CI runs them from the repository root:
#
#     LOWERBOUND_BIN=target/release/lowerbound bash clients/python/ci.sh
#
# A fresh virtual environment in a temporary directory, `pip install "./clients/python[gym,ws,test]"`
# (the package as a user installs it, not the source tree), `mypy --strict` on the package, the
# examples and the tests, then pytest against the real server binary (the tests start it on a free
# loopback port with a temporary database, and run the examples too). Prints a summary and
# exits non-zero on any failure, or when a test was skipped (here nothing may be missing).
# Needs CPython 3.10 or later with pip and venv, and access to PyPI. PYTHON picks the
# interpreter (default python3).
set -uo pipefail

kit="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$kit/../.." && pwd)"
python="${PYTHON:-python3}"
export LOWERBOUND_BIN="${LOWERBOUND_BIN:-$repo/target/release/lowerbound}"
case "$LOWERBOUND_BIN" in /*) ;; *) LOWERBOUND_BIN="$PWD/$LOWERBOUND_BIN" ;; esac
# The tests fail rather than skip when the binary is missing.
export CI="${CI:-true}"
export PYTHONDONTWRITEBYTECODE=1
export PIP_DISABLE_PIP_VERSION_CHECK=1

work="$(mktemp -d "${TMPDIR:-/tmp}/lowerbound-python-ci.XXXXXX")"
trap 'rm -rf "$work"' EXIT
started=$SECONDS
results=()
failed=0

# Runs one named step, its output to the terminal and to a log; records pass or fail.
run_step() {
  local name="$1"
  shift
  local t0=$SECONDS
  printf '\n=== %s\n' "$name"
  if "$@" 2>&1 | tee "$work/step.log"; then
    results+=("PASS  $name ($((SECONDS - t0)) s)")
  else
    results+=("FAIL  $name ($((SECONDS - t0)) s)")
    failed=1
  fi
}

summary() {
  printf '\n=== summary (%d s)\n' "$((SECONDS - started))"
  printf '%s\n' "${results[@]}"
  [ -n "${pytest_line:-}" ] && printf 'pytest: %s\n' "$pytest_line"
  if [ "$failed" = 0 ]; then echo "python kit: all checks passed"; else echo "python kit: FAILED"; fi
}

check_python() {
  "$python" - <<'EOF'
import sys
print(sys.version)
if sys.version_info < (3, 10):
    sys.exit("the Python kit needs Python 3.10 or later")
EOF
}

check_binary() {
  if [ ! -x "$LOWERBOUND_BIN" ]; then
    echo "no server binary at $LOWERBOUND_BIN: build it with cargo build --release or set LOWERBOUND_BIN" >&2
    return 1
  fi
  "$LOWERBOUND_BIN" --version 2>/dev/null || echo "server binary: $LOWERBOUND_BIN"
}

venv() {
  "$python" -m venv "$work/venv" &&
    "$work/venv/bin/python" -m pip install --quiet --upgrade pip &&
    "$work/venv/bin/python" -m pip install --quiet "$kit[gym,ws,test]" &&
    "$work/venv/bin/python" -m pip list 2>/dev/null |
      grep -i -E '^(lowerbound|gymnasium|numpy|websockets|pytest|mypy) '
}

installed() {
  # The installed package, not the checkout: import it from elsewhere.
  (cd "$work" && "$work/venv/bin/python" - <<'EOF'
import importlib.util, pathlib
from lowerbound import Game
import lowerbound.gym, lowerbound.ws, lowerbound.bot, lowerbound.hunt
spec = importlib.util.find_spec("lowerbound")
location = pathlib.Path(spec.origin).parent
assert (location / "py.typed").is_file(), "py.typed is missing"
assert "site-packages" in str(location), location
print("lowerbound", lowerbound.__version__, "from", location)
EOF
  ) && [ -x "$work/venv/bin/lowerbound-bot" ] && "$work/venv/bin/lowerbound-bot" --help >/dev/null &&
    echo "lowerbound-bot: $work/venv/bin/lowerbound-bot" &&
    [ -x "$work/venv/bin/lowerbound-hunt" ] && "$work/venv/bin/lowerbound-hunt" --help >/dev/null &&
    echo "lowerbound-hunt: $work/venv/bin/lowerbound-hunt"
}

types() {
  # The package's source, then the examples and tests against the installed package (as a
  # user's mypy sees it: through its py.typed).
  (cd "$kit" && "$work/venv/bin/mypy" --strict --cache-dir "$work/mypy-cache" src/lowerbound &&
    "$work/venv/bin/mypy" --strict --cache-dir "$work/mypy-cache" examples tests)
}

core() {
  # Without extras the package installs nothing else, and says what an extra is for.
  "$python" -m venv "$work/core" &&
    "$work/core/bin/python" -m pip install --quiet "$kit" &&
    (cd "$work" && "$work/core/bin/python" - <<'EOF'
import subprocess, sys
from lowerbound import Game, GridMap, IllegalMove, ProblemError, ServerUnreachable
import lowerbound.bot, lowerbound.hunt
names = subprocess.run([sys.executable, "-m", "pip", "list", "--format=freeze"],
                       capture_output=True, text=True, check=True).stdout.split()
extra = sorted(n.split("==")[0] for n in names
               if n.split("==")[0].lower() not in ("lowerbound", "pip", "setuptools", "wheel"))
assert not extra, f"the core installed more than itself: {extra}"
try:
    Game("http://127.0.0.1:9", "id", "token").use_websocket()
    raise SystemExit("use_websocket worked without websockets")
except ImportError as e:
    assert "lowerbound[ws]" in str(e), e
try:
    import lowerbound.gym
    raise SystemExit("lowerbound.gym imported without gymnasium")
except ImportError as e:
    assert "lowerbound[gym]" in str(e), e
print("core install: standard library only, the extras named")
EOF
    )
}

tests() {
  (cd "$kit" && PATH="$work/venv/bin:$PATH" "$work/venv/bin/python" -m pytest \
    -p no:cacheprovider -ra tests)
}

run_step "python" check_python
run_step "server binary" check_binary
if [ "$failed" = 0 ]; then
  run_step "fresh venv: pip install ./clients/python[gym,ws,test]" venv
fi
if [ "$failed" = 0 ]; then
  run_step "the installed package" installed
  run_step "pip install ./clients/python (no extras)" core
  run_step "mypy --strict" types
  run_step "pytest (client, resign, retries, types, grid map, pictures, bot, hunt, WebSocket, gym, examples)" tests
  pytest_line="$(grep -E '^=+ .*(passed|failed|error|skipped).* in [0-9.]+s' "$work/step.log" | tail -n 1 | tr -d '=' | sed 's/^ *//; s/ *$//')"
  if [ -z "$pytest_line" ]; then
    failed=1
    results+=("FAIL  pytest printed no summary line")
  elif [[ "$pytest_line" == *skipped* ]]; then
    failed=1
    results+=("FAIL  tests were skipped (every extra and the binary are installed here)")
  fi
fi
summary
exit "$failed"
