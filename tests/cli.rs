//! The built binary on a fixture photo: JSON on stdout, `--dump`, `--overlay`, and clean errors.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plantbranch"))
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn analyze_prints_json_writes_overlay_and_dumps_every_stage() {
    let dir = scratch("cli-dump");
    let overlay = dir.join("out.png");
    let dump = dir.join("stages");
    let out = bin()
        .args(["analyze", fixture("original_image.jpg").to_str().unwrap(), "--preset", "paper"])
        .args(["--set", "min_area_px=60", "--overlay", overlay.to_str().unwrap(), "--dump", dump.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (w, h) = (json["image"]["width"].as_f64().unwrap(), json["image"]["height"].as_f64().unwrap());
    assert_eq!((w, h), (400.0, 713.0));
    let branches = json["branches"].as_array().unwrap();
    assert_eq!(json["count"].as_u64().unwrap() as usize, branches.len());
    for (k, b) in branches.iter().enumerate() {
        assert_eq!(b["id"].as_u64().unwrap() as usize, k + 1);
        for end in ["start", "end"] {
            let (x, y) = (b[end][0].as_f64().unwrap(), b[end][1].as_f64().unwrap());
            assert!((-0.5..=w - 0.5).contains(&x) && (-0.5..=h - 0.5).contains(&y), "{b}");
        }
    }
    assert_eq!(json["params"]["preset"], "paper");
    assert_eq!(json["params"]["min_area_px"], 60);
    assert_eq!(json["params"]["sigmas"], serde_json::json!([0.55]));
    assert!(json.get("overlay_png").is_none(), "the CLI never prints the overlay");
    assert_eq!(image::open(&overlay).unwrap().width(), 400);
    for file in
        ["gray.npy", "vesselness.npy", "mask.png", "filtered.png", "accumulator.npy", "lines.png", "overlay.png"]
    {
        let meta = std::fs::metadata(dump.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(meta.len() > 0, "{file} is empty");
    }
    let gray = plantbranch::npy::read_npy::<f32>(&std::fs::read(dump.join("gray.npy")).unwrap()).unwrap();
    assert_eq!(gray.0, vec![713, 400]);
    let acc = plantbranch::npy::read_npy::<u32>(&std::fs::read(dump.join("accumulator.npy")).unwrap()).unwrap();
    assert_eq!(acc.0[1], 180);
}

#[test]
fn bad_input_exits_non_zero_with_one_line() {
    let dir = scratch("cli-errors");
    let text = dir.join("notes.jpg");
    std::fs::write(&text, "not a photo").unwrap();
    // A photo cut off at 30 % of its bytes: the decoder would fill the rest with grey.
    let cut = dir.join("cut.jpg");
    let whole = std::fs::read(fixture("original_img.jpg")).unwrap();
    std::fs::write(&cut, &whole[..whole.len() * 3 / 10]).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["analyze".into(), dir.join("missing.jpg").display().to_string()], "cannot read"),
        (vec!["analyze".into(), cut.display().to_string()], "truncated"),
        (vec!["analyze".into(), text.display().to_string()], "not a recognised image"),
        (
            vec!["analyze".into(), fixture("original_img.jpg").display().to_string(), "--set".into(), "beta=0".into()],
            "beta",
        ),
        (
            vec![
                "analyze".into(),
                fixture("original_img.jpg").display().to_string(),
                "--set".into(),
                "sigmas=1e6".into(),
            ],
            "sigmas",
        ),
        (
            vec![
                "analyze".into(),
                fixture("original_img.jpg").display().to_string(),
                "--set".into(),
                "colour=red".into(),
            ],
            "colour",
        ),
        (
            vec!["analyze".into(), fixture("original_img.jpg").display().to_string(), "--set".into(), "novalue".into()],
            "KEY=VALUE",
        ),
        (
            vec![
                "analyze".into(),
                fixture("original_img.jpg").display().to_string(),
                "--max-pixels".into(),
                "1000".into(),
            ],
            "too large",
        ),
    ];
    for (args, needle) in cases {
        let out = bin().args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(out.status.code(), Some(1), "{args:?}: not a clean exit (panic?): {stderr}");
        assert!(stderr.contains(needle), "{args:?}: `{stderr}` lacks `{needle}`");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn a_closed_stdout_is_an_error_message_not_a_panic() {
    // `plantbranch analyze … | head -1`: the reader is gone before the JSON is written.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = bin()
        .args(["analyze", &fixture("original_img.jpg").display().to_string()])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("cannot write the analysis to stdout"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
}
