// End-to-end test of the upload page (GET /) in Debian's headless Chromium, driven by playwright-core.
//
//   PLANTBRANCH_URL=http://127.0.0.1:8080 node tests/browser/upload.spec.mjs
//
// Uploads tests/fixtures/original_image.jpg through the page's camera input (preset `default`), waits
// for the count, checks it and the branch table against a direct POST /v1/analyze with the same
// preset, checks the overlay image is shown at the overlay's natural size, saves
// target/browser/upload.png, then switches the preset to `paper` and checks again. Without API keys it
// also checks the field behaviours: the 12 MP photo in PLANTBRANCH_BIG_PHOTO is sent downscaled to
// 2048 px (the request body measured), or whole with "full resolution" ticked; a photo chosen while
// the browser is offline is queued (IndexedDB) and shown waiting, then sent and shown once online.
// Exits 0 on success, 1 with a message on failure. tests/browser.rs runs it against a real server.

import assert from "node:assert/strict";
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

import { chromium } from "playwright-core";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const base = process.env.PLANTBRANCH_URL;
// Set when the server runs with --api-keys: the page must ask for the key and send it.
const apiKey = process.env.PLANTBRANCH_API_KEY || "";
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const fixture = join(root, "tests", "fixtures", "original_image.jpg");
const screenshot = join(root, "target", "browser", apiKey ? "upload-with-key.png" : "upload.png");

if (!base) {
  console.error("upload.spec.mjs: set PLANTBRANCH_URL to the service's base URL, e.g. http://127.0.0.1:8080");
  process.exit(2);
}

/** What the API itself answers for the same photo and preset. */
async function directAnalysis(preset) {
  const form = new FormData();
  form.append("image", new Blob([readFileSync(fixture)], { type: "image/jpeg" }), "original_image.jpg");
  form.append("params", JSON.stringify({ preset }));
  const headers = { accept: "application/json" };
  if (apiKey) headers.authorization = `Bearer ${apiKey}`;
  const response = await fetch(new URL("/v1/analyze", base), { method: "POST", body: form, headers });
  assert.equal(response.status, 200, `direct POST /v1/analyze answered ${response.status}`);
  return response.json();
}

/** Width and height of a PNG from its IHDR chunk. */
function pngSize(base64) {
  const png = Buffer.from(base64, "base64");
  assert.equal(png.toString("latin1", 1, 4), "PNG", "overlay_png is a PNG");
  return { width: png.readUInt32BE(16), height: png.readUInt32BE(20) };
}

/** Waits for the page's answer, then compares it with the API's for `preset`; returns the count. */
async function checkResult(page, preset) {
  const expected = await directAnalysis(preset);
  // The count appears when the analysis has arrived, or an error box does.
  await page.waitForFunction(
    () => document.getElementById("count").textContent !== "" || !document.getElementById("error").hidden,
    null,
    { timeout: 60_000 },
  );
  assert.ok(await page.locator("#error").isHidden(), `the page shows an error: ${await page.locator("#error").textContent()}`);
  const count = Number(await page.locator("#count").textContent());
  assert.equal(count, expected.count, `${preset}: the page's count equals the API's`);
  assert.ok(await page.locator("#count").isVisible(), "the count is visible");
  assert.match(await page.locator("#facts").textContent(), new RegExp(`preset ${preset}`));

  const rows = page.locator("#branches tr");
  assert.equal(await rows.count(), expected.branches.length, "one table row per branch");
  for (const [i, b] of expected.branches.entries()) {
    const cells = await rows.nth(i).locator("td").allTextContents();
    // Order and path length (DESIGN §4a) show "—" where the analysis has none.
    const order = Number.isInteger(b.order) ? String(b.order) : "—";
    const path = typeof b.path_length_px === "number" ? b.path_length_px.toFixed(1) : "—";
    assert.deepEqual(cells, [String(b.id), b.angle_deg.toFixed(1), b.length_px.toFixed(1), order, path], `row ${i + 1}`);
    const swatch = await rows.nth(i).locator(".swatch").evaluate((el) => getComputedStyle(el).backgroundColor);
    const [r, g, bl] = [1, 3, 5].map((k) => parseInt(b.color.slice(k, k + 2), 16));
    assert.equal(swatch, `rgb(${r}, ${g}, ${bl})`, `row ${i + 1} swatch is the branch colour ${b.color}`);
  }

  const picture = page.locator("#picture");
  assert.ok(await picture.isVisible(), "the overlay is visible");
  const shown = await picture.evaluate((img) => ({
    src: img.currentSrc.slice(0, 22),
    complete: img.complete,
    width: img.naturalWidth,
    height: img.naturalHeight,
    box: img.getBoundingClientRect().width,
  }));
  assert.equal(shown.src, "data:image/png;base64,", "the picture is the overlay PNG");
  assert.ok(shown.complete && shown.box > 100, `the overlay is rendered (${shown.box} CSS px wide)`);
  assert.deepEqual({ width: shown.width, height: shown.height }, pngSize(expected.overlay_png), "the overlay's natural size");
  return count;
}

/** The size of the body of a request the page sent. */
async function bodySize(request) {
  const body = request.postDataBuffer();
  if (body) return body.length;
  const length = Number((await request.allHeaders())["content-length"]);
  assert.ok(Number.isFinite(length) && length > 0, "the upload's size is known");
  return length;
}

/** Waits for the next POST /v1/analyze the page sends and its answer; returns both. */
async function nextUpload(page, act) {
  const sent = page.waitForRequest((r) => r.method() === "POST" && r.url().endsWith("/v1/analyze"), { timeout: 60_000 });
  const answered = page.waitForResponse((r) => r.url().endsWith("/v1/analyze"), { timeout: 120_000 });
  await act();
  const request = await sent;
  const size = await bodySize(request);
  const response = await answered;
  assert.equal(response.status(), 200, `the upload was answered ${response.status()}`);
  return { size, report: await response.json() };
}

/** The field behaviours: a big photo is downscaled before sending; offline photos wait and go out by themselves. */
async function fieldChecks(page) {
  const big = process.env.PLANTBRANCH_BIG_PHOTO;
  assert.ok(big, "tests/browser.rs passes a 12 MP photo in PLANTBRANCH_BIG_PHOTO");
  const bigBytes = readFileSync(big).length;
  // Back to the default preset: the page re-sends the current photo; let that upload finish first.
  await nextUpload(page, () => page.selectOption("#preset", "default"));
  await page.waitForFunction(() => document.getElementById("count").textContent !== "", null, { timeout: 60_000 });
  const camera = page.locator("#camera");

  // 4000 × 3000 stored, EXIF orientation 6 (shown 3000 × 4000): sent as a 1536 × 2048 JPEG.
  const small = await nextUpload(page, () => camera.setInputFiles(big));
  assert.ok(small.size < bigBytes / 3, `the upload is ${small.size} bytes, the photo ${bigBytes}`);
  assert.ok(Math.max(small.report.image.width, small.report.image.height) <= 2048, JSON.stringify(small.report.image));
  assert.deepEqual([small.report.image.width, small.report.image.height], [1536, 2048], "upright, long side 2048 px");
  await page.waitForFunction(() => document.getElementById("count").textContent !== "", null, { timeout: 60_000 });

  // Ticked "full resolution": the photo as taken.
  await page.locator("#full-resolution").check();
  const full = await nextUpload(page, () => camera.setInputFiles(big));
  assert.ok(full.size >= bigBytes, `full resolution sends the whole photo (${full.size} of ${bigBytes} bytes)`);
  assert.deepEqual([full.report.image.width, full.report.image.height], [3000, 4000]);
  await page.locator("#full-resolution").uncheck();

  // Offline: the photo is queued and shown waiting; back online, it is sent and its result shown.
  const expected = await directAnalysis("default");
  await page.waitForFunction(() => document.querySelectorAll("#queue li").length === 0, null, { timeout: 60_000 });
  await page.context().setOffline(true);
  await camera.setInputFiles(fixture);
  await page.waitForFunction(() => document.querySelector("#queue li .state")?.textContent === "waiting", null, { timeout: 30_000 });
  assert.equal(await page.locator("#count").textContent(), "", "nothing is shown before the photo is sent");
  assert.match(await page.locator("#network").textContent(), /Offline/);
  // The queue is on the device (IndexedDB), not only in the page's memory.
  const stored = await page.evaluate(() => new Promise((resolve) => {
    const open = indexedDB.open("plantbranch");
    open.onsuccess = () => {
      const r = open.result.transaction("queue").objectStore("queue").getAll();
      r.onsuccess = () => resolve(r.result.map((e) => ({ name: e.name, size: e.blob.size })));
    };
  }));
  assert.equal(stored.length, 1, `one photo is queued in IndexedDB: ${JSON.stringify(stored)}`);
  assert.equal(stored[0].size, readFileSync(fixture).length, "a photo within 2048 px is sent as taken");
  await page.context().setOffline(false);
  await page.waitForFunction(() => document.getElementById("count").textContent !== "", null, { timeout: 60_000 });
  assert.equal(Number(await page.locator("#count").textContent()), expected.count, "the queued photo's result is shown");
  await page.waitForFunction(() => document.querySelectorAll("#queue li").length === 0, null, { timeout: 30_000 });
  assert.ok(await page.locator("#history li").count() >= 3, "the last results are kept on the device");
  console.log(`field checks OK: 12 MP photo (${bigBytes} bytes) sent as ${small.size} bytes, ` +
    `${small.report.image.width} × ${small.report.image.height} px; an offline photo was sent once online`);
}

// A fresh profile each run (playwright passes it as --user-data-dir); a tablet in portrait.
const userDataDir = mkdtempSync(join(tmpdir(), "plantbranch-chromium-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath,
  headless: true,
  viewport: { width: 800, height: 1280 },
  hasTouch: true,
  deviceScaleFactor: 1,
  args: [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
  ],
});
let failed = false;
try {
  const page = context.pages()[0] ?? (await context.newPage());
  const consoleErrors = [];
  page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  const requests = [];
  page.on("request", (r) => requests.push(r.url()));

  await page.goto(new URL("/", base).href);
  assert.equal(await page.title(), "plantbranch: count the branches in a photo");
  const camera = page.locator('#camera[type="file"][accept="image/*"][capture="environment"]');
  assert.equal(await camera.count(), 1, "a camera input with capture=environment");
  assert.equal(await page.locator("#preset").inputValue(), "default", "the default preset is preselected");

  let first;
  if (apiKey) {
    // Without a key the service says 401, and the page shows the problem.
    assert.ok(await page.locator("#key").isVisible(), "the page asks for an API key");
    await camera.setInputFiles(fixture);
    await page.locator("#error").waitFor({ state: "visible", timeout: 60_000 });
    assert.equal(await page.locator("#error-title").textContent(), "Unauthorized");
    assert.match(await page.locator("#error-detail").textContent(), /Authorization: Bearer/);
    // With the key it works, and the key is remembered on this device.
    await page.locator("#key").fill(apiKey);
    await page.locator("#key").dispatchEvent("change");
    await page.locator("#analyse").click();
    first = await checkResult(page, "default");
    await page.reload();
    assert.equal(await page.locator("#key").inputValue(), apiKey, "the key is kept in localStorage");
    await camera.setInputFiles(fixture);
    await checkResult(page, "default");
  } else {
    assert.ok(await page.locator("#key").isHidden(), "no key field when the API is open");
    // The photo as a tablet would hand it over; the page starts the upload at once.
    await camera.setInputFiles(fixture);
    first = await checkResult(page, "default");
  }
  mkdirSync(dirname(screenshot), { recursive: true });
  await page.screenshot({ path: screenshot, fullPage: true });

  // Another preset re-analyses the same photo.
  await page.selectOption("#preset", "paper");
  const second = await checkResult(page, "paper");

  if (!apiKey) await fieldChecks(page);

  assert.ok(requests.every((u) => u.startsWith(base) || u.startsWith("data:") || u.startsWith("blob:")),
    `no request leaves the service: ${requests.filter((u) => !u.startsWith(base)).join(", ")}`);
  // The 401 of the keyed run is logged by Chromium as a failed resource load; nothing else may be.
  const unexpected = consoleErrors.filter((m) => !(apiKey && m.includes("status of 401")));
  assert.deepEqual(unexpected, [], "no script errors");
  console.log(`upload page OK${apiKey ? " (with an API key)" : ""}: default ${first}, paper ${second} (the API's counts); screenshot ${screenshot}`);
} catch (e) {
  failed = true;
  console.error(`upload.spec.mjs: ${e.stack || e}`);
} finally {
  await context.close();
  rmSync(userDataDir, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
