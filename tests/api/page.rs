//! The upload page's HTML (its behaviour in a browser is tests/browser.rs).

use crate::helpers::*;

#[tokio::test]
async fn the_upload_page_is_self_contained_and_tablet_ready() {
    let app = spawn_app().await;
    let response = app.client.get(app.url("/")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    assert!(response.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let html = response.text().await.unwrap();
    for expected in [
        r#"<meta name="viewport" content="width=device-width, initial-scale=1">"#,
        r#"type="file" accept="image/*" capture="environment""#,
        r#"<select id="preset""#,
        r#"<option value="default" selected>"#,
        r#"<option value="paper">"#,
        r#"<progress id="progress""#,
        "upload.onprogress",
        r#"id="count""#,
        r#"id="branches""#,
        "data:image/png;base64,",
        r#"role="alert""#,
        r#"<body data-auth="open">"#,
    ] {
        assert!(html.contains(expected), "the page has {expected}");
    }
    // No external assets: every src/href is local, and nothing is fetched from another host.
    assert!(!html.contains("<script src") && !html.contains("<link rel=\"stylesheet\""), "inline CSS and JS");
    assert!(!html.contains("http://") && !html.contains("https://"), "no absolute URL");
}

#[tokio::test]
async fn with_api_keys_the_page_asks_for_one() {
    let app = spawn_app_with(|c| c.api_keys = plantbranch::config::ApiKeys::new(["k"])).await;
    let html = app.client.get(app.url("/")).send().await.unwrap().text().await.unwrap();
    assert!(html.contains(r#"<body data-auth="bearer">"#));
    assert!(html.contains("localStorage") && html.contains("\"Bearer \""));
    assert!(!html.contains(">k<"), "the key itself is not in the page");
}
