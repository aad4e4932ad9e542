//! `GET /`: the upload page. For now a placeholder that points at the API reference.

use axum::response::Html;

const PAGE: &str = r#"<!doctype html>
<html lang="en">
<head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>plantbranch</title></head>
<body>
<h1>plantbranch</h1>
<p>Finds, counts and draws the branches of a plant in a photo.
Send a photo to <code>POST /v1/analyze</code>; see the <a href="/docs">API reference</a>.</p>
</body>
</html>
"#;

/// The landing page.
#[utoipa::path(get, path = "/", tag = "pages",
    responses((status = 200, description = "An HTML page", body = String, content_type = "text/html")))]
pub async fn index() -> Html<&'static str> {
    Html(PAGE)
}
