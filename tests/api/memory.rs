//! Peak memory under a hostile batch stays within a bound computed from the configured limits.
//!
//! The batch runs in a child process of this test binary (the `#[ignore]`d test below, selected by
//! name), so the peak resident set (`VmHWM`) it reports is the service's alone, not that of the
//! other tests running in parallel here.

use std::process::Command;
use std::time::Duration;

use image::RgbImage;
use plantbranch::test_noise::SplitMix64;

use plantbranch::pipeline::decode::DecodeLimits;

use crate::helpers::*;

const MIB: u64 = 1 << 20;
/// The child's limits: 8 MiB bodies, 4 MP images, 2 workers + 2 queued.
const MAX_BODY_BYTES: u64 = 8 * MIB;
const MAX_PIXELS: u64 = 4_000_000;
const WORKERS: u64 = 2;
const QUEUE: u64 = 2;
/// A body is buffered at most twice while it is read (the chunks, then one contiguous copy).
const BODY_COPIES: u64 = 2;
/// Bytes a pixel an analysis may hold at once at full resolution: RGB decode and copy (6), grey
/// (4), per-scale Hessian and eigenvalues (~20), vesselness and its running maximum (8), mask,
/// labels and overlay (~10) — rounded up to 64.
const BYTES_PER_PIXEL: u64 = 64;
/// The runtime, the test harness, thread stacks and allocator slack above the idle baseline.
const SLACK: u64 = 64 * MIB;

/// The peak resident set bound: every admitted body buffered, every worker analysing a
/// largest-allowed image, above the idle process.
fn bound_bytes(baseline: u64) -> u64 {
    baseline + (WORKERS + QUEUE) * BODY_COPIES * MAX_BODY_BYTES + WORKERS * MAX_PIXELS * BYTES_PER_PIXEL + SLACK
}

/// `VmHWM` or `VmRSS` of this process, bytes.
fn status_kib(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("Linux /proc");
    let line = status.lines().find(|l| l.starts_with(field)).expect("the field exists");
    let kib: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

/// Random-looking RGB bytes, so PNG cannot compress them.
fn noise(w: u32, h: u32) -> RgbImage {
    let mut rng = SplitMix64::new(0x9E37_79B9_7F4A_7C15);
    let bytes = (0..w as usize * h as usize * 3).map(|_| (rng.next_u64() >> 32) as u8).collect();
    RgbImage::from_raw(w, h, bytes).unwrap()
}

/// The Deployment's memory limit (deploy/deployment.yaml, `resources.limits.memory`).
const DEPLOYMENT_MEMORY: u64 = 1536 * MIB;

/// Runs the `#[ignore]`d test `name` in a child process of this binary; returns its report line.
fn run_child(name: &str) -> String {
    let output = Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--ignored", "--nocapture", "--test-threads=1"])
        .env("PLANTBRANCH_TEST_MEMORY_CHILD", "1")
        .output()
        .expect("the test binary runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "the child failed:\n{stdout}\n{stderr}");
    stdout
        .lines()
        .find_map(|l| l.find("peak rss:").map(|at| l[at..].to_string()))
        .unwrap_or_else(|| panic!("no report in\n{stdout}"))
}

#[tokio::test]
async fn a_burst_of_largest_uploads_with_16_workers_stays_under_the_memory_plan() {
    println!("{}", run_child("memory::largest_uploads_burst_in_its_own_process"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "run by a_burst_of_largest_uploads_with_16_workers_stays_under_the_memory_plan in a process of its own"]
async fn largest_uploads_burst_in_its_own_process() {
    if std::env::var_os("PLANTBRANCH_TEST_MEMORY_CHILD").is_none() {
        return;
    }
    // The Deployment's limit and body and pixel limits, but 16 workers (and the default 32 queued):
    // a node with more cores configured the obvious way.
    let mut used = None;
    let app = spawn_app_with(|c| {
        c.memory.memory_bytes = Some(DEPLOYMENT_MEMORY);
        c.pool.workers = 16;
        c.pool.queue = 32;
        c.limits.timeout = Duration::from_secs(300);
        used = Some(c.clone());
    })
    .await;
    let config = used.unwrap();
    let plan = *app.state.memory_plan();
    // The largest uploads allowed: 40 MP (the pixel limit) as a PNG within the 20 MiB body limit, and
    // as a progressive JPEG, whose decoders hold every coefficient of the photo until the last scan.
    // A smooth background and three dark stems: the PNG compresses to well within the body limit.
    let photo = RgbImage::from_fn(7300, 5479, |x, y| {
        let stem = (3600..3680).contains(&x) || (x + y) % 2400 < 40 && y > 1500;
        if stem { image::Rgb([70, 50, 30]) } else { image::Rgb([150 + (y / 100) as u8, 180 - (x / 200) as u8, 140]) }
    });
    let png = axum::body::Bytes::from(png_bytes(&photo));
    drop(photo);
    assert!(png.len() <= config.limits.max_body_bytes, "{} bytes", png.len());
    let jpeg = axum::body::Bytes::from(fixture("synthetic_40mp_progressive.jpg"));
    for body in [&png, &jpeg] {
        let header =
            plantbranch::pipeline::decode::read_header(body, &DecodeLimits { max_pixels: 40_000_000 }).unwrap();
        assert!(header.pixels() > 39_900_000 && header.pixels() <= 40_000_000, "{header:?}");
    }
    assert_eq!(app.post_raw(&fixture("setaria_small_plant_rgb.png"), "image/png", "?overlay=none").await.status(), 200);
    let baseline = status_kib("VmRSS:");

    let mut tasks = Vec::new();
    for k in 0..24 {
        let (body, content_type) = if k % 2 == 0 { (png.clone(), "image/png") } else { (jpeg.clone(), "image/jpeg") };
        let (client, url) = (app.client.clone(), app.url("/v1/analyze?overlay=none"));
        tasks.push(tokio::spawn(async move {
            let response = client.post(url).header("content-type", content_type).body(body).send().await.unwrap();
            response.status().as_u16()
        }));
    }
    let mut statuses = Vec::new();
    for task in tasks {
        statuses.push(task.await.unwrap());
    }
    assert!(statuses.iter().all(|s| [200, 503].contains(s)), "{statuses:?}");
    let ok = statuses.iter().filter(|&&s| s == 200).count();
    assert!(ok >= 2, "{statuses:?}");
    let peak = status_kib("VmHWM:");
    // The plan's bound is the service's; this process also holds the two request bodies.
    let bound = plan.bound_bytes(&config) + (png.len() + jpeg.len()) as u64;
    println!(
        "peak rss: {} MiB (baseline {} MiB; plan: {} slots, pixel budget {} MP, bound {} MiB of {} MiB); {ok} × 200, {} × 503",
        peak / MIB,
        baseline / MIB,
        plan.slots,
        plan.pixel_budget / 1_000_000,
        bound / MIB,
        DEPLOYMENT_MEMORY / MIB,
        statuses.len() - ok
    );
    assert!(plan.bound_bytes(&config) <= DEPLOYMENT_MEMORY, "{plan:?}");
    assert!(peak <= bound, "peak RSS {} MiB exceeds the bound {} MiB", peak / MIB, bound / MIB);
}

#[tokio::test]
async fn peak_memory_under_a_hostile_batch_is_bounded_by_the_limits() {
    let output = Command::new(std::env::current_exe().unwrap())
        .args(["memory::hostile_batch_in_its_own_process", "--exact", "--ignored", "--nocapture", "--test-threads=1"])
        .env("PLANTBRANCH_TEST_MEMORY_CHILD", "1")
        .output()
        .expect("the test binary runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "the child failed:\n{stdout}\n{stderr}");
    let report = stdout
        .lines()
        .find_map(|l| l.find("peak rss:").map(|at| &l[at..]))
        .unwrap_or_else(|| panic!("no report in\n{stdout}"));
    println!("{report}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "run by peak_memory_under_a_hostile_batch_is_bounded_by_the_limits in a process of its own"]
async fn hostile_batch_in_its_own_process() {
    if std::env::var_os("PLANTBRANCH_TEST_MEMORY_CHILD").is_none() {
        return; // in a shared process the peak would include the other tests'
    }
    let app = spawn_app_with(|c| {
        c.limits.max_body_bytes = MAX_BODY_BYTES as usize;
        c.limits.max_pixels = MAX_PIXELS;
        c.limits.timeout = Duration::from_secs(120);
        c.pool.workers = WORKERS as usize;
        c.pool.queue = QUEUE as usize;
    })
    .await;
    // The largest bodies allowed: noise PNGs just under the byte limit (2.7 MP), and a photo at
    // exactly the pixel limit; both analysed at full resolution with three scales.
    let big_png = png_bytes(&noise(1600, 1700));
    assert!(big_png.len() as u64 <= MAX_BODY_BYTES && big_png.len() as u64 > MAX_BODY_BYTES * 9 / 10);
    let full_photo = jpeg_bytes(&synthetic_photo(2000, 2000), 90);
    let bombs = [png_declaring(100_000, 100_000), png_declaring(1, 4_000_000)];
    let query = "?max_side_px=0&sigmas=1,2,4&overlay=none";
    // Warm up (threads, pools, code pages), then take the idle baseline.
    assert_eq!(app.post_raw(&fixture("setaria_small_plant_rgb.png"), "image/png", query).await.status(), 200);
    let baseline = status_kib("VmRSS:");

    // Three waves: 20 largest bodies at once; then largest-pixel photos with pixel bombs; then
    // both mixed. Beyond the 4 slots, requests are refused before their bodies are buffered.
    let wave = |k: usize| match k {
        0..20 => (big_png.clone(), "image/png"),
        20..30 => {
            if k % 2 == 0 {
                (full_photo.clone(), "image/jpeg")
            } else {
                (bombs[k % 4 / 2].clone(), "image/png")
            }
        }
        _ => {
            if k % 3 == 0 {
                (bombs[k % 2].clone(), "image/png")
            } else {
                (big_png.clone(), "image/png")
            }
        }
    };
    let mut statuses = Vec::new();
    for requests in [0..20, 20..30, 30..45] {
        let mut tasks = Vec::new();
        for k in requests {
            let (client, url, (body, content_type)) =
                (app.client.clone(), app.url(&format!("/v1/analyze{query}")), wave(k));
            tasks.push(tokio::spawn(async move {
                let sent = client.post(url).header("content-type", content_type).body(body).send().await;
                sent.ok().map(|response| response.status().as_u16())
            }));
        }
        for task in tasks {
            statuses.push(task.await.unwrap());
        }
    }
    for status in statuses.iter().flatten() {
        assert!([200, 422, 503].contains(status), "unexpected status {status}: {statuses:?}");
    }
    assert!(statuses.contains(&Some(200)) && statuses.contains(&Some(422)), "{statuses:?}");
    assert_eq!(app.post_raw(&fixture("setaria_small_plant_rgb.png"), "image/png", query).await.status(), 200);

    let peak = status_kib("VmHWM:");
    let bound = bound_bytes(baseline);
    println!(
        "peak rss: {} MiB (baseline {} MiB, bound {} MiB = baseline + {}×{}×{} MiB bodies + {}×{} MP×{} B + {} MiB); statuses {statuses:?}",
        peak / MIB,
        baseline / MIB,
        bound / MIB,
        WORKERS + QUEUE,
        BODY_COPIES,
        MAX_BODY_BYTES / MIB,
        WORKERS,
        MAX_PIXELS / 1_000_000,
        BYTES_PER_PIXEL,
        SLACK / MIB
    );
    assert!(peak <= bound, "peak RSS {} MiB exceeds the bound {} MiB", peak / MIB, bound / MIB);
}
