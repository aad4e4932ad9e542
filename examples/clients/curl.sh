#!/usr/bin/env bash
# Count the branches in a photo with curl: saves the overlay PNG and prints the count.
#
#   examples/clients/curl.sh [IMAGE] [PRESET]
#
# PLANTBRANCH_URL (default http://localhost:8080), PLANTBRANCH_API_KEY (when the service has keys),
# OVERLAY (where to save the overlay, default overlay.png).
set -euo pipefail
url="${PLANTBRANCH_URL:-http://localhost:8080}"
image="${1:-tests/fixtures/original_image.jpg}"
preset="${2:-default}"
overlay="${OVERLAY:-overlay.png}"

auth=()
if [ -n "${PLANTBRANCH_API_KEY:-}" ]; then auth=(-H "Authorization: Bearer ${PLANTBRANCH_API_KEY}"); fi
headers="$(mktemp)"
trap 'rm -f "$headers"' EXIT

# Accept: image/png answers with the overlay itself and the count in X-Branch-Count.
status="$(curl -sS "${auth[@]}" -H 'Accept: image/png' \
    -F "image=@${image}" -F "params={\"preset\":\"${preset}\"};type=application/json" \
    -D "$headers" -o "$overlay" -w '%{http_code}' "${url}/v1/analyze")"
if [ "$status" != 200 ]; then
    # An error is problem+json: {"type", "title", "status", "detail"}.
    echo "HTTP ${status}: $(cat "$overlay")" >&2
    rm -f "$overlay"
    exit 1
fi
count="$(tr -d '\r' < "$headers" | sed -n 's/^[Xx]-[Bb]ranch-[Cc]ount: *//p')"
echo "count: ${count} (overlay saved to ${overlay})"
