//! Graceful shutdown of the real binary: SIGTERM while a request is in flight.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::helpers::*;

#[tokio::test]
async fn sigterm_lets_the_request_in_flight_finish_then_exits_0() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_plantbranch"))
        .args(["serve", "--addr", "127.0.0.1:0", "--log-format", "json", "--workers", "1", "--queue", "0"])
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("the binary starts");
    // Read the log on a thread (draining it so the child never blocks) and pass the address on.
    let stdout = child.stdout.take().unwrap();
    let (addr_tx, addr_rx) = mpsc::channel::<String>();
    let log = std::thread::spawn(move || {
        let mut lines = Vec::new();
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(entry) = serde_json::from_str::<Value>(&line)
                && entry["message"] == "listening"
            {
                let _ = addr_tx.send(entry["addr"].as_str().unwrap_or_default().to_string());
            }
            lines.push(line);
        }
        lines
    });
    let addr = addr_rx.recv_timeout(Duration::from_secs(20)).expect("the service logs its address");
    let base = format!("http://{addr}");
    let client = reqwest::Client::new();

    // A large photo analysed at full size with a full-size overlay: hundreds of milliseconds.
    let big = jpeg_bytes(&synthetic_photo(3000, 3000), 85);
    let request = tokio::spawn({
        let client = client.clone();
        let url = format!("{base}/v1/analyze?max_side_px=0&overlay_max_side_px=8192");
        async move {
            client.post(url).header("content-type", "image/jpeg").header("accept", "image/png").body(big).send().await
        }
    });
    // With one permit, readiness turns 503 exactly while the analysis holds it: then it is in flight.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        assert!(!request.is_finished(), "the request finished before it was seen in flight");
        assert!(Instant::now() < deadline, "the request never got in flight");
        let ready = client.get(format!("{base}/readyz")).send().await.unwrap();
        if ready.status() == 503 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let killed = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());

    let response = request.await.unwrap().expect("the in-flight request is answered");
    assert_eq!(response.status(), 200);
    assert!(response.headers().contains_key("x-branch-count"));
    let png = response.bytes().await.unwrap();
    let overlay = image::load_from_memory_with_format(&png, image::ImageFormat::Png).unwrap();
    assert_eq!((overlay.width(), overlay.height()), (3000, 3000));

    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "the service did not exit after SIGTERM");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert_eq!(status.code(), Some(0), "exit status");
    let lines = log.join().unwrap();
    assert!(lines.iter().any(|l| l.contains("shutting down")), "{lines:?}");
    let request_line = lines
        .iter()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .find(|e| e["message"] == "request" && e["route"] == "/v1/analyze")
        .expect("a request log line");
    assert_eq!(request_line["status"], 200);
    assert_eq!(request_line["method"], "POST");
    assert!(request_line["latency_ms"].as_f64().is_some());
    assert!(request_line["count"].as_u64().is_some());
}
