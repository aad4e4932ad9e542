//! Overload: many times the capacity at once gets only answers or quick refusals, and the service
//! is back to normal as soon as the load stops.

use std::sync::Arc;
use std::time::{Duration, Instant};

use plantbranch::config::Config;
use tokio::sync::Mutex;

use crate::helpers::*;

/// A service with 1 worker and 2 queued (3 slots), then `adjust`.
async fn one_worker_app(adjust: impl FnOnce(&mut Config)) -> TestApp {
    spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 2;
        adjust(c);
    })
    .await
}

#[tokio::test]
async fn load_far_beyond_capacity_gets_only_200_or_503_and_recovers() {
    const CLIENTS: usize = 64;
    const REQUESTS_PER_CLIENT: usize = 5;
    let timeout = Duration::from_secs(20);
    // 3 slots for 64 clients.
    let app = one_worker_app(|c| c.limits.timeout = timeout).await;
    let jpeg = Arc::new(jpeg_bytes(&synthetic_photo(384, 512), 85));
    let outcomes = Arc::new(Mutex::new(Vec::<(u16, Duration, Option<String>)>::new()));
    let mut clients = Vec::new();
    for _ in 0..CLIENTS {
        // A client (and its connections) of its own, as separate devices would.
        let (client, url, jpeg, outcomes) =
            (reqwest::Client::new(), app.url("/v1/analyze?overlay=none"), jpeg.clone(), outcomes.clone());
        clients.push(tokio::spawn(async move {
            for _ in 0..REQUESTS_PER_CLIENT {
                let (response, latency) = post_jpeg(&client, &url, &jpeg).await;
                let status = response.status().as_u16();
                let retry_after = response.headers().get("retry-after").map(|v| v.to_str().unwrap().to_string());
                let content_type = response.headers()["content-type"].to_str().unwrap().to_string();
                let body = response.bytes().await.expect("the body arrives");
                match status {
                    200 => assert_eq!(content_type, "application/json"),
                    503 => {
                        assert_eq!(content_type, "application/problem+json");
                        assert!(String::from_utf8_lossy(&body).contains("/problems/overloaded"));
                    }
                    other => panic!("status {other}: {}", String::from_utf8_lossy(&body)),
                }
                outcomes.lock().await.push((status, latency, retry_after));
            }
        }));
    }
    for client in clients {
        client.await.expect("no client failed");
    }
    let outcomes = outcomes.lock().await;
    assert_eq!(outcomes.len(), CLIENTS * REQUESTS_PER_CLIENT);
    let mut ok: Vec<Duration> = outcomes.iter().filter(|o| o.0 == 200).map(|o| o.1).collect();
    let refused: Vec<_> = outcomes.iter().filter(|o| o.0 == 503).collect();
    assert!(!ok.is_empty(), "some requests must be served");
    assert!(!refused.is_empty(), "64 clients on 3 slots must see refusals");
    for (_, _, retry_after) in &refused {
        let seconds: u64 = retry_after.as_deref().expect("503 carries Retry-After").parse().unwrap();
        assert!(seconds >= 1);
    }
    ok.sort();
    let p99 = ok[(ok.len() * 99).div_ceil(100) - 1];
    println!(
        "overload: {} × 200, {} × 503, p99 of the 200s {:.1} ms (timeout {} ms)",
        ok.len(),
        refused.len(),
        p99.as_secs_f64() * 1e3,
        timeout.as_millis()
    );
    // Admitted requests are answered within the configured timeout, however long the line outside.
    assert!(p99 <= timeout, "p99 {p99:?} beyond the timeout {timeout:?}");
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"overloaded\"}").await, refused.len() as f64);
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"timeout\"}").await, 0.0);

    // Right after the load: ready, every slot free, a normal request served.
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
    assert_eq!(app.state.admission().available(), app.state.admission().capacity());
    assert_eq!(app.metric("plantbranch_queue_depth").await, 0.0);
    let response = app.post_raw(&jpeg, "image/jpeg", "?overlay=none").await;
    assert_eq!(response.status(), 200);
}

/// One closed-loop client's answers: status, latency and `Retry-After`.
type Outcomes = Vec<(u16, Duration, Option<u64>)>;

/// Posts `jpeg` to `url` as `image/jpeg`: the response, and how long until its head arrived.
async fn post_jpeg(client: &reqwest::Client, url: &str, jpeg: &[u8]) -> (reqwest::Response, Duration) {
    let started = Instant::now();
    let response = client
        .post(url)
        .header("content-type", "image/jpeg")
        .body(jpeg.to_vec())
        .send()
        .await
        .expect("every request is answered");
    (response, started.elapsed())
}

/// `clients` closed-loop clients, each sending the next request the moment the last is answered
/// (as a load generator does), for `duration`; every answer must be 200 or the overload problem.
async fn closed_loop(app: &TestApp, clients: usize, jpeg: Arc<Vec<u8>>, duration: Duration) -> Outcomes {
    let deadline = Instant::now() + duration;
    let mut tasks = Vec::new();
    for _ in 0..clients {
        let (client, url, jpeg) = (reqwest::Client::new(), app.url("/v1/analyze?overlay=none"), jpeg.clone());
        tasks.push(tokio::spawn(async move {
            let mut outcomes = Outcomes::new();
            while Instant::now() < deadline {
                let (response, latency) = post_jpeg(&client, &url, &jpeg).await;
                let status = response.status().as_u16();
                let retry_after = response.headers().get("retry-after").map(|v| v.to_str().unwrap().parse().unwrap());
                let body = response.bytes().await.expect("the body arrives");
                match status {
                    200 => {}
                    503 => assert!(String::from_utf8_lossy(&body).contains("/problems/overloaded")),
                    other => panic!("status {other}: {}", String::from_utf8_lossy(&body)),
                }
                outcomes.push((status, latency, retry_after));
            }
            outcomes
        }));
    }
    let mut all = Outcomes::new();
    for task in tasks {
        all.extend(task.await.expect("no client failed"));
    }
    all
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn closed_loop_clients_beyond_capacity_keep_the_worker_serving() {
    const CLIENTS: usize = 32;
    let wait = Duration::from_millis(50);
    let app = one_worker_app(|c| c.pool.admission_wait = wait).await;
    let jpeg = Arc::new(jpeg_bytes(&synthetic_photo(384, 512), 85));
    // What the one worker serves to one client alone, then to 32 clients on its 3 slots.
    let duration = Duration::from_secs(3);
    let alone = closed_loop(&app, 1, jpeg.clone(), duration).await;
    let crowd = closed_loop(&app, CLIENTS, jpeg.clone(), duration).await;
    let served = |o: &Outcomes| o.iter().filter(|o| o.0 == 200).count();
    let refused: Vec<_> = crowd.iter().filter(|o| o.0 == 503).collect();
    let mut refusal_ms: Vec<f64> = refused.iter().map(|o| o.1.as_secs_f64() * 1e3).collect();
    refusal_ms.sort_by(f64::total_cmp);
    println!(
        "closed loop: alone {} × 200 in {duration:?}; {CLIENTS} clients {} × 200, {} × 503 (p50 {:.1} ms)",
        served(&alone),
        served(&crowd),
        refused.len(),
        refusal_ms.get(refusal_ms.len() / 2).copied().unwrap_or(f64::NAN)
    );
    assert_eq!(served(&alone), alone.len(), "one client alone is never refused");
    assert!(!refused.is_empty(), "{CLIENTS} clients on 3 slots must see refusals");
    // Each refusal waited for a slot first, so refusals cannot crowd out the worker: at most one
    // per client per wait, not thousands a second.
    for (_, latency, retry_after) in &refused {
        assert!(*latency >= wait, "a 503 after {latency:?}, before the admission wait of {wait:?}");
        assert!(retry_after.expect("503 carries Retry-After") >= 1);
    }
    assert!(refused.len() as f64 <= CLIENTS as f64 * duration.as_secs_f64() / wait.as_secs_f64());
    // The worker keeps serving: a healthy share of what it serves one client alone.
    assert!(
        served(&crowd) * 2 >= served(&alone),
        "{} × 200 under {CLIENTS} clients against {} alone",
        served(&crowd),
        served(&alone)
    );
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"overloaded\"}").await, refused.len() as f64);

    // At once after the load: nobody waiting, every slot free, ready.
    assert_eq!(app.state.admission().waiting(), 0);
    assert_eq!(app.state.admission().available(), app.state.admission().capacity());
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
}

#[tokio::test]
async fn a_request_waiting_for_a_slot_gets_it_when_one_frees() {
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 0;
        c.pool.admission_wait = Duration::from_secs(20);
    })
    .await;
    let held = app.state.admission().try_admit().expect("the only permit");
    let png = fixture("setaria_small_plant_rgb.png");
    let request = tokio::spawn({
        let (client, url, png) = (app.client.clone(), app.url("/v1/analyze?overlay=none"), png.clone());
        async move { client.post(url).header("content-type", "image/png").body(png).send().await.unwrap().status() }
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    while app.state.admission().waiting() == 0 {
        assert!(Instant::now() < deadline, "the request never waited for the slot");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // While it waits, the service is saturated: not ready.
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 503);
    drop(held);
    assert_eq!(request.await.unwrap(), 200);
    assert_eq!(app.state.admission().waiting(), 0);
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"overloaded\"}").await, 0.0);

    // With no wait, the same request is refused at once.
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 0;
        c.pool.admission_wait = Duration::ZERO;
    })
    .await;
    let _held = app.state.admission().try_admit().expect("the only permit");
    problem(app.post_raw(&png, "image/png", "?overlay=none").await, 503, "overloaded").await;
}

#[tokio::test]
async fn the_admission_waiting_gauge_counts_a_request_while_it_waits() {
    const GAUGE: &str = "plantbranch_admission_waiting";
    let app = one_worker_app(|c| c.pool.admission_wait = Duration::from_secs(20)).await;
    let held: Vec<_> = std::iter::from_fn(|| app.state.admission().try_admit()).collect();
    assert_eq!(held.len(), app.state.admission().capacity(), "every slot held");
    assert_eq!(app.metric(GAUGE).await, 0.0);
    let png = fixture("setaria_small_plant_rgb.png");
    let request = tokio::spawn({
        let (client, url, png) = (app.client.clone(), app.url("/v1/analyze?overlay=none"), png.clone());
        async move { client.post(url).header("content-type", "image/png").body(png).send().await.unwrap().status() }
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    while app.metric(GAUGE).await == 0.0 {
        assert!(Instant::now() < deadline, "the gauge never showed the waiting request");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(app.metric(GAUGE).await, 1.0);
    assert_eq!(app.state.admission().waiting(), 1);
    // A slot freed ends the wait...
    drop(held);
    assert_eq!(request.await.unwrap(), 200);
    assert_eq!(app.metric(GAUGE).await, 0.0);

    // ...and so does the wait running out.
    let app = one_worker_app(|c| c.pool.admission_wait = Duration::from_millis(100)).await;
    let _held: Vec<_> = std::iter::from_fn(|| app.state.admission().try_admit()).collect();
    problem(app.post_raw(&png, "image/png", "?overlay=none").await, 503, "overloaded").await;
    assert_eq!(app.metric(GAUGE).await, 0.0);
}
