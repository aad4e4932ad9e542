//! The client examples of docs/service.md (`examples/clients/`) run against a real server: curl
//! always, Python and Node when the machine has them.

use std::path::PathBuf;
use std::process::{Command, Output};

use plantbranch::config::ApiKeys;

use crate::helpers::*;

const KEY: &str = "example-key-1";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn available(program: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {program}")]).output().is_ok_and(|o| o.status.success())
}

/// Runs `program args…` in the repository root with the service's URL and `key`.
async fn run(app: &TestApp, program: &str, args: &[&str], key: Option<&str>) -> Output {
    let mut command = Command::new(program);
    command.current_dir(root()).args(args).env("PLANTBRANCH_URL", &app.base).env_remove("PLANTBRANCH_API_KEY");
    if let Some(key) = key {
        command.env("PLANTBRANCH_API_KEY", key);
    }
    // One file a run: the tests run in parallel, and one's overlay must not be read as another's
    // error body.
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let overlay = std::env::temp_dir().join(format!("plantbranch-example-{}-{n}.png", std::process::id()));
    command.env("OVERLAY", &overlay);
    let output = tokio::task::spawn_blocking(move || command.output()).await.unwrap().expect("the example starts");
    let _ = std::fs::remove_file(overlay);
    output
}

fn stdout_of(output: &Output) -> String {
    let text = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(output.status.success(), "{text}\n{}", String::from_utf8_lossy(&output.stderr));
    text
}

#[tokio::test]
async fn the_client_examples_print_the_count() {
    assert!(available("curl"), "curl is needed for the curl example");
    let app = spawn_app_with(|c| c.api_keys = ApiKeys::new([KEY])).await;
    let image = "tests/fixtures/original_image.jpg";
    let expected = library_analysis(&fixture("original_image.jpg"), &[("preset", "paper")]).branches.len();
    let line = format!("count: {expected}");

    let curl = stdout_of(&run(&app, "bash", &["examples/clients/curl.sh", image, "paper"], Some(KEY)).await);
    assert!(curl.starts_with(&format!("{line} (overlay saved to")), "{curl}");

    let mut ran = vec!["curl"];
    if available("python3") {
        let python = stdout_of(&run(&app, "python3", &["examples/clients/client.py", image, "paper"], Some(KEY)).await);
        assert!(python.starts_with(&format!("{line}\n")), "{python}");
        assert_eq!(python.lines().filter(|l| l.trim_start().starts_with("branch ")).count(), expected);
        ran.push("python3");
    }
    if available("node") {
        let node = stdout_of(&run(&app, "node", &["examples/clients/client.mjs", image, "paper"], Some(KEY)).await);
        assert!(node.starts_with(&format!("{line}\n")), "{node}");
        ran.push("node");
    }
    eprintln!("client examples run: {ran:?}");
}

#[tokio::test]
async fn the_curl_example_reports_a_problem_and_fails() {
    assert!(available("curl"), "curl is needed for the curl example");
    let app = spawn_app_with(|c| c.api_keys = ApiKeys::new([KEY])).await;
    let output = run(&app, "bash", &["examples/clients/curl.sh", "tests/fixtures/original_image.jpg"], None).await;
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("HTTP 401: ") && stderr.contains("problems/unauthorized"), "{stderr}");
}
