#!/usr/bin/env bash
# Fuzzes the running service against its own OpenAPI document with schemathesis (PyPI, in a venv
# under target/): no 5xx, and every status, content type, header and body as documented.
# Safe to run again: it installs schemathesis only when missing. Exits non-zero on any failure.
#   SCHEMATHESIS_EXAMPLES  test cases per operation and phase (default 100)
#   SCHEMATHESIS_SEED      the generator's seed (default fixed, so CI runs are reproducible)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/schemathesis-venv
if [ ! -x "$venv/bin/st" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check schemathesis
fi

# The test profile: the binary `cargo test` builds next, so neither build undoes the other.
cargo build --locked --quiet --profile test --bin plantbranch
bin="${CARGO_TARGET_DIR:-target}/debug/plantbranch"
log=$(mktemp)
RUST_LOG=warn,plantbranch::startup=info "$bin" serve --addr 127.0.0.1:0 --log-format json \
  --workers 2 --queue 8 --timeout-ms 20000 --body-timeout-ms 20000 >"$log" 2>&1 &
pid=$!
cleanup() {
  kill "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rm -f "$log"
}
trap cleanup EXIT

# The service logs the address it bound (port 0 picks a free one); then /healthz must answer.
addr=""
for _ in $(seq 1 300); do
  addr=$(grep -o '"addr":"[^"]*"' "$log" | head -n 1 | cut -d '"' -f 4 || true)
  [ -n "$addr" ] && break
  kill -0 "$pid" 2>/dev/null || { cat "$log"; echo "schemathesis: the service did not start"; exit 1; }
  sleep 0.1
done
[ -n "$addr" ] || { cat "$log"; echo "schemathesis: the service logged no address"; exit 1; }
"$venv/bin/python" - "http://$addr/healthz" <<'EOF'
import sys, time, urllib.request
for _ in range(100):
    try:
        if urllib.request.urlopen(sys.argv[1], timeout=2).status == 200:
            sys.exit(0)
    except OSError:
        time.sleep(0.1)
sys.exit("schemathesis: /healthz never answered 200")
EOF

"$venv/bin/st" run "http://$addr/openapi.json" \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance,response_schema_conformance \
  --phases examples,coverage,fuzzing \
  --max-examples "${SCHEMATHESIS_EXAMPLES:-100}" \
  --seed "${SCHEMATHESIS_SEED:-20130101}" \
  --workers 2 \
  --request-timeout 30 \
  --suppress-health-check too_slow,filter_too_much \
  --warnings off
kill -0 "$pid" 2>/dev/null || { cat "$log"; echo "schemathesis: the service died during the run"; exit 1; }
echo "schemathesis: ok"
