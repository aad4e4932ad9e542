// Count the branches in a photo with Node 20+'s built-in fetch, FormData and Blob (no packages).
//
//   node examples/clients/client.mjs [IMAGE] [PRESET]
//
// PLANTBRANCH_URL (default http://localhost:8080), PLANTBRANCH_API_KEY (when the service has keys).
import { readFile } from "node:fs/promises";
import { basename } from "node:path";

const url = (process.env.PLANTBRANCH_URL ?? "http://localhost:8080").replace(/\/$/, "");
const image = process.argv[2] ?? "tests/fixtures/original_image.jpg";
const preset = process.argv[3] ?? "default";

const form = new FormData();
form.append("image", new Blob([await readFile(image)]), basename(image));
// overlay=none: skip the base64 overlay PNG when only the numbers are wanted.
form.append("params", new Blob([JSON.stringify({ preset, overlay: "none" })], { type: "application/json" }));

const headers = { accept: "application/json" };
if (process.env.PLANTBRANCH_API_KEY) headers.authorization = `Bearer ${process.env.PLANTBRANCH_API_KEY}`;

const response = await fetch(`${url}/v1/analyze`, { method: "POST", body: form, headers });
const body = await response.json();
if (!response.ok) {
  // problem+json: type, title, status, detail
  console.error(`HTTP ${response.status}: ${body.title}: ${body.detail}`);
  process.exit(1);
}
console.log(`count: ${body.count}`);
for (const b of body.branches) {
  console.log(`  branch ${b.id}: angle ${b.angle_deg.toFixed(1)} deg, length ${b.length_px.toFixed(1)} px, colour ${b.color}`);
}
