#!/usr/bin/env bash
# Checks that the OpenAPI document the server serves (/v1/openapi.json, the same as
# api/openapi.json) says exactly what the server does: schemathesis runs every check, in
# every phase (examples, coverage, fuzzing and the stateful phase that follows the
# document's links), against a fresh server with a throwaway database.
#
#   bash tools/schemathesis.sh [EXTRA SCHEMATHESIS RUN OPTIONS...]
#
# Environment:
#   LOWERBOUND_BIN   the server binary (default target/release/lowerbound)
#   PYTHON           a Python 3.11 or newer for schemathesis' venv (default python3)
#   ST_REPORT_DIR    if set, schemathesis' JUnit and NDJSON reports are written there
#
# Extra options are passed on to `schemathesis run`, e.g. `--include-path /v1/games` to
# look at one resource, or `--phases stateful` to rerun one phase.
#
# Exit status: 0 when schemathesis found nothing and the server logged no error; non-zero
# otherwise (schemathesis' own status when it failed).
set -euo pipefail

# A pinned schemathesis (and the Hypothesis it generates data with), so that a run with the
# same seed sends the same requests everywhere; raise both together, on purpose.
SCHEMATHESIS_VERSION=4.32.5
HYPOTHESIS_VERSION=6.177.1

bin=${LOWERBOUND_BIN:-target/release/lowerbound}
python=${PYTHON:-python3}
if [ ! -x "$bin" ]; then
  echo "schemathesis.sh: no server binary at $bin (cargo build --release, or set LOWERBOUND_BIN)" >&2
  exit 2
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
if ! "$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "schemathesis.sh: schemathesis $SCHEMATHESIS_VERSION needs Python 3.11 or newer; set PYTHON" >&2
  exit 2
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/lowerbound-schemathesis.XXXXXX")
server_pid=
schemathesis_pid=
stop() {
  if [ -n "$1" ] && kill -0 "$1" 2>/dev/null; then
    kill -TERM "$1" 2>/dev/null || true
    wait "$1" 2>/dev/null || true
  fi
}
cleanup() {
  stop "$schemathesis_pid"
  stop "$server_pid"
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

step() { printf '\n=== %s\n' "$1"; }

step "schemathesis $SCHEMATHESIS_VERSION in a fresh venv"
"$python" -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check \
  "schemathesis==$SCHEMATHESIS_VERSION" "hypothesis==$HYPOTHESIS_VERSION"
"$work/venv/bin/schemathesis" --version

step "server"
# A free port, a database nobody else uses; `synchronous=off` because durability does not
# matter for a database thrown away afterwards and it makes moves faster. The per-address
# limits are off (0): schemathesis sends thousands of requests from one address and creates
# many games, and a 429 from a limit would hide what the request itself gets.
NO_COLOR=1 "$bin" serve \
  --listen 127.0.0.1:0 \
  --database-url "sqlite://$work/lowerbound.db?mode=rwc&synchronous=off" \
  --requests-per-second 0 \
  --live-games-per-client 0 \
  --ws-messages-per-second 0 \
  >"$work/server.out" 2>"$work/server.log" &
server_pid=$!
# The server prints `listening on http://ADDR` once it accepts connections.
url=
for _ in $(seq 1 300); do
  url=$(sed -n 's/^listening on \(http:[^ ]*\).*/\1/p' "$work/server.out" | head -n 1)
  [ -n "$url" ] && break
  if ! kill -0 "$server_pid" 2>/dev/null; then
    echo "schemathesis.sh: the server exited before it listened:" >&2
    cat "$work/server.log" >&2
    exit 2
  fi
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "schemathesis.sh: the server did not listen within 30 s" >&2
  exit 2
fi
echo "listening on $url"

reports=()
if [ -n "${ST_REPORT_DIR:-}" ]; then
  mkdir -p "$ST_REPORT_DIR"
  reports=(--report junit,ndjson --report-dir "$(cd "$ST_REPORT_DIR" && pwd)")
fi

step "schemathesis run"
# Every check is switched on here rather than with `--checks all`, because a command-line
# selection overrides the two refinements below.
#
# First: in the stateful phase the bearer token of POST /v1/games/{id}/moves and of a
# tournament's cancel and next comes from a link (`Bearer {$response.body#/token}`), and
# schemathesis' `ignored_auth` check counts any credential it did not configure itself as
# generated, hence invalid, so it reports every accepted request there as "API accepts invalid
# authentication". The check still runs for these operations in the other phases, where the
# tokens really are made up.
#
# Second: a move request the schema admits may still be refused for the game's state, as the
# protocol says: 409 seq_mismatch, 410 game_finished, 422 illegal_move. Those count as the
# server accepting valid data; anything else (a 400 above all) is still reported.
#
# Third: creating a game or a tournament is refused with 400 for rules across fields that JSON
# Schema cannot state, which the document names: an inline map's rows of one length with one
# `S`, a start on a free cell of the named map, an entrant's `name@version` once, a house
# strategy fit for every cell's family, at most 10000 games. Every rule a schema can state is
# in the document (each adversary's parameters, the rays' τ table rows, the line's models,
# every range and length), so a 400 there is still checked for its problem and content type.
cat >"$work/schemathesis.toml" <<'TOML'
[checks]
enabled = true

[[operations]]
include-operation-id = ["post_moves", "cancel_tournament", "next_game"]
phases.stateful.checks.ignored_auth.enabled = false

[[operations]]
include-operation-id = "post_moves"
checks.positive_data_acceptance.expected-statuses = ["2xx", 401, 404, 409, 410, 422, 429]

[[operations]]
include-operation-id = ["create_game", "create_tournament"]
checks.positive_data_acceptance.expected-statuses = ["2xx", 400, 404, 429]
TOML
started=$SECONDS
status=0
# Run from the temporary directory: whatever schemathesis writes (reports, caches) stays
# out of the work tree.
(
  cd "$work"
  args=(
    # The document as the server serves it, so the server under test is its source.
    "$url/v1/openapi.json"
    # Every phase, the stateful one (chains of calls along the document's links) included.
    --phases examples,coverage,fuzzing,stateful
    # Both valid and invalid data (the default, stated so the run does not depend on it).
    --mode all
    # Bounded and reproducible: 40 test cases per operation, a fixed seed, one worker (so
    # requests do not interleave), and no example database carried over from earlier runs.
    --max-examples 40
    --seed 1
    --workers 1
    --generation-database none
    # A hung request fails that test case instead of hanging the run.
    --request-timeout 10
    # Report every failing test case of a scenario, not just its first failure.
    --continue-on-failure
    # The WebSocket route cannot be tested over plain HTTP: a valid request switches the
    # connection to another protocol (101), which schemathesis counts as an error and which
    # breaks the next request on the same connection. tests/it/ws.rs covers it.
    --exclude-operation-id game_socket
    # The server and its tokens are throwaway: show the full requests and responses, so the
    # printed curl commands reproduce a failure exactly.
    --output-sanitize false
    --output-truncate false
    "${reports[@]}"
    "$@"
  )
  exec "$work/venv/bin/schemathesis" --config-file "$work/schemathesis.toml" run "${args[@]}"
) &
# In the background and waited for, so that an interrupt stops the run (and the server) at
# once instead of after schemathesis has finished.
schemathesis_pid=$!
wait "$schemathesis_pid" || status=$?
schemathesis_pid=
elapsed=$((SECONDS - started))

# Anything the server logged as an error (a panic, a 500's hidden detail, a WebSocket task
# that failed) is a failure too, even when no response showed it.
server_errors=$(grep -c -E 'ERROR|panicked' "$work/server.log" || true)

step "summary"
echo "schemathesis $SCHEMATHESIS_VERSION against $("$bin" --version 2>/dev/null || basename "$bin"): exit status $status, ${elapsed} s"
if [ "$server_errors" -gt 0 ]; then
  echo "the server logged $server_errors error line(s):"
  grep -E 'ERROR|panicked' "$work/server.log" | head -n 20
fi
if [ "$status" -ne 0 ]; then
  echo "FAILED: schemathesis reported failures or errors (see above)"
  exit "$status"
fi
if [ "$server_errors" -gt 0 ]; then
  echo "FAILED: the server logged errors"
  exit 1
fi
echo "PASSED"
