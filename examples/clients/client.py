#!/usr/bin/env python3
"""Count the branches in a photo with Python's standard library only (urllib, no `requests`).

    python3 examples/clients/client.py [IMAGE] [PRESET]

PLANTBRANCH_URL (default http://localhost:8080), PLANTBRANCH_API_KEY (when the service has keys).
"""
import json
import os
import sys
import urllib.error
import urllib.request
import uuid


def analyze(url, image_path, params, api_key=None):
    """POST the photo as multipart/form-data (parts `image` and `params`); returns the analysis JSON."""
    boundary = uuid.uuid4().hex
    with open(image_path, "rb") as f:
        image = f.read()
    name = os.path.basename(image_path)
    body = b"".join([
        f"--{boundary}\r\n".encode(),
        f'Content-Disposition: form-data; name="image"; filename="{name}"\r\n'.encode(),
        b"Content-Type: application/octet-stream\r\n\r\n",
        image,
        f"\r\n--{boundary}\r\n".encode(),
        b'Content-Disposition: form-data; name="params"\r\n',
        b"Content-Type: application/json\r\n\r\n",
        json.dumps(params).encode(),
        f"\r\n--{boundary}--\r\n".encode(),
    ])
    headers = {"Content-Type": f"multipart/form-data; boundary={boundary}", "Accept": "application/json"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    request = urllib.request.Request(f"{url}/v1/analyze", data=body, headers=headers, method="POST")
    with urllib.request.urlopen(request, timeout=120) as response:
        return json.load(response)


def main():
    url = os.environ.get("PLANTBRANCH_URL", "http://localhost:8080").rstrip("/")
    image = sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/original_image.jpg"
    preset = sys.argv[2] if len(sys.argv) > 2 else "default"
    try:
        # overlay=none: skip the base64 overlay PNG when only the numbers are wanted.
        report = analyze(url, image, {"preset": preset, "overlay": "none"}, os.environ.get("PLANTBRANCH_API_KEY"))
    except urllib.error.HTTPError as e:
        problem = json.load(e)  # problem+json: type, title, status, detail
        sys.exit(f"HTTP {e.code}: {problem['title']}: {problem['detail']}")
    print(f"count: {report['count']}")
    for b in report["branches"]:
        print(f"  branch {b['id']}: angle {b['angle_deg']:.1f} deg, length {b['length_px']:.1f} px, colour {b['color']}")


if __name__ == "__main__":
    main()
