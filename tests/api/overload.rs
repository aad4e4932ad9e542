//! Overload: many times the capacity at once gets only answers or quick refusals, and the service
//! is back to normal as soon as the load stops.

use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::Mutex;

use crate::helpers::*;

#[tokio::test]
async fn load_far_beyond_capacity_gets_only_200_or_503_and_recovers() {
    const CLIENTS: usize = 64;
    const REQUESTS_PER_CLIENT: usize = 5;
    let timeout = Duration::from_secs(20);
    // 1 worker and 2 queued: 3 slots for 64 clients.
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 2;
        c.limits.timeout = timeout;
    })
    .await;
    let jpeg = Arc::new(jpeg_bytes(&synthetic_photo(384, 512), 85));
    let outcomes = Arc::new(Mutex::new(Vec::<(u16, Duration, Option<String>)>::new()));
    let mut clients = Vec::new();
    for _ in 0..CLIENTS {
        // A client (and its connections) of its own, as separate devices would.
        let (client, url, jpeg, outcomes) =
            (reqwest::Client::new(), app.url("/v1/analyze?overlay=none"), jpeg.clone(), outcomes.clone());
        clients.push(tokio::spawn(async move {
            for _ in 0..REQUESTS_PER_CLIENT {
                let started = Instant::now();
                let response = client
                    .post(&url)
                    .header("content-type", "image/jpeg")
                    .body(jpeg.to_vec())
                    .send()
                    .await
                    .expect("every request is answered");
                let latency = started.elapsed();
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
