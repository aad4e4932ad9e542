//! The bound on open connections (`--max-connections`): beyond it a new connection is refused
//! (closed unread) while the admitted ones go on being served; `/metrics` counts both.

use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::helpers::*;

/// One `GET /healthz` on a kept-alive connection; the status line, or `None` when the connection
/// was closed without an answer.
async fn healthz(stream: &mut TcpStream) -> Option<String> {
    stream.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n").await.ok()?;
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        match stream.read(&mut byte).await {
            Ok(1) => head.push(byte[0]),
            _ => return None,
        }
    }
    let head = String::from_utf8_lossy(&head).to_string();
    let length: usize = head
        .lines()
        .find_map(|l| l.to_ascii_lowercase().strip_prefix("content-length:").map(|v| v.trim().parse().unwrap()))
        .unwrap_or(0);
    let mut body = vec![0u8; length];
    stream.read_exact(&mut body).await.ok()?;
    head.lines().next().map(str::to_string)
}

/// A sample of the service's own registry (a request to `/metrics` would need a connection).
fn metric(app: &TestApp, series: &str) -> f64 {
    let text = app.state.metrics().render();
    text.lines().find_map(|l| l.strip_prefix(series).and_then(|v| v.trim().parse().ok())).unwrap_or(0.0)
}

#[tokio::test]
async fn connections_beyond_the_bound_are_refused_while_the_admitted_are_served() {
    let app = spawn_app_with(|c| c.server.max_connections = 2).await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let mut held = Vec::new();
    for _ in 0..2 {
        let mut stream = TcpStream::connect(&addr).await.unwrap();
        assert_eq!(healthz(&mut stream).await.as_deref(), Some("HTTP/1.1 200 OK"));
        held.push(stream);
    }
    assert_eq!(metric(&app, "plantbranch_connections_open"), 2.0);
    for _ in 0..3 {
        let mut extra = TcpStream::connect(&addr).await.unwrap();
        assert_eq!(healthz(&mut extra).await, None, "a connection beyond the bound is closed unanswered");
    }
    assert_eq!(metric(&app, "plantbranch_connections_refused_total"), 3.0);
    // The admitted connections are served on as before.
    for stream in &mut held {
        assert_eq!(healthz(stream).await.as_deref(), Some("HTTP/1.1 200 OK"));
    }
    // One admitted connection closes: its slot frees (the server sees the close a moment later) and
    // the next connection is served.
    drop(held.pop());
    while metric(&app, "plantbranch_connections_open") > 1.0 {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut next = TcpStream::connect(&addr).await.unwrap();
    assert_eq!(healthz(&mut next).await.as_deref(), Some("HTTP/1.1 200 OK"));
    assert_eq!(metric(&app, "plantbranch_connections_open"), 2.0);
    assert_eq!(metric(&app, "plantbranch_connections_refused_total"), 3.0);
}
