//! `GET /openapi.json` and `GET /docs`: the OpenAPI document and an HTML reference rendered from
//! it on the server (no scripts, no external assets, nothing downloaded at build time).

use std::fmt::Write;
use std::sync::OnceLock;

use axum::http::header;
use axum::response::{Html, IntoResponse};
use serde_json::Value;

use crate::http::openapi::document_json;

/// The OpenAPI 3.1 document of this service.
#[utoipa::path(get, path = "/openapi.json", tag = "documentation",
    responses((status = 200, description = "The OpenAPI 3.1 document", body = Object, content_type = "application/json")))]
pub async fn openapi_json() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "application/json")], document_json())
}

/// A human-readable API reference.
#[utoipa::path(get, path = "/docs", tag = "documentation",
    responses((status = 200, description = "An HTML page", body = String, content_type = "text/html")))]
pub async fn docs() -> Html<&'static str> {
    static PAGE: OnceLock<String> = OnceLock::new();
    Html(PAGE.get_or_init(|| {
        let doc: Value = serde_json::from_str(document_json()).expect("the document is JSON");
        render_reference(&doc)
    }))
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn text<'a>(v: &'a Value, key: &str) -> &'a str {
    v.get(key).and_then(Value::as_str).unwrap_or_default()
}

/// A short type expression of a JSON schema: `string`, `integer`, `array of number`, `Problem`, …
fn type_of(schema: &Value) -> String {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        return r.rsplit('/').next().unwrap_or(r).to_string();
    }
    if let Some(alts) = schema.get("oneOf").or_else(|| schema.get("anyOf")).and_then(Value::as_array) {
        return alts.iter().map(type_of).collect::<Vec<_>>().join(" | ");
    }
    let kind = match schema.get("type") {
        Some(Value::String(t)) => t.clone(),
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect::<Vec<_>>().join(" | "),
        _ => "any".into(),
    };
    match schema.get("items") {
        Some(items) if kind.starts_with("array") => format!("{kind} of {}", type_of(items)),
        _ => kind,
    }
}

/// Renders the paths, parameters, bodies, responses and schemas of `doc` as one HTML page.
pub fn render_reference(doc: &Value) -> String {
    let info = &doc["info"];
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{title} API reference</title>\n\
<style>body{{font-family:system-ui,sans-serif;max-width:60rem;margin:auto;padding:1rem;line-height:1.4}}\
table{{border-collapse:collapse;width:100%}}td,th{{border:1px solid #ccc;padding:.25rem .5rem;text-align:left;vertical-align:top}}\
code,pre{{background:#f4f4f4}}pre{{padding:.5rem;overflow:auto}}h3{{border-top:1px solid #ccc;padding-top:1rem}}\
.m{{font-weight:bold;text-transform:uppercase}}</style></head>\n<body>\n<h1>{title} <small>{version}</small></h1>\n<p>{desc}</p>\n\
<p>The machine-readable document: <a href=\"/openapi.json\">/openapi.json</a> (OpenAPI {oas}).</p>\n<h2>Endpoints</h2>\n",
        title = escape(text(info, "title")),
        version = escape(text(info, "version")),
        desc = escape(text(info, "description")),
        oas = escape(text(doc, "openapi")),
    );
    let empty = serde_json::Map::new();
    for (path, item) in doc["paths"].as_object().unwrap_or(&empty) {
        for (method, op) in item.as_object().unwrap_or(&empty) {
            let _ = write!(
                h,
                "<h3 id=\"{id}\"><span class=\"m\">{m}</span> <code>{p}</code></h3>\n<p><b>{s}</b></p>\n{d}",
                id = escape(text(op, "operationId")),
                m = escape(method),
                p = escape(path),
                s = escape(text(op, "summary")),
                d = paragraph(text(op, "description")),
            );
            if let Some(params) = op.get("parameters").and_then(Value::as_array) {
                h.push_str("<table><tr><th>parameter</th><th>in</th><th>type</th><th>description</th></tr>\n");
                for p in params {
                    let _ = writeln!(
                        h,
                        "<tr><td><code>{}</code>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                        escape(text(p, "name")),
                        if p["required"].as_bool() == Some(true) { " (required)" } else { "" },
                        escape(text(p, "in")),
                        escape(&type_of(&p["schema"])),
                        escape(text(p, "description")),
                    );
                }
                h.push_str("</table>\n");
            }
            if let Some(body) = op.get("requestBody") {
                let _ = write!(h, "<p>Request body: {}</p>\n<ul>\n", escape(text(body, "description")));
                for (media, content) in body["content"].as_object().unwrap_or(&empty) {
                    let _ = writeln!(h, "<li><code>{}</code>{}</li>", escape(media), schema_suffix(content));
                }
                h.push_str("</ul>\n");
            }
            h.push_str("<table><tr><th>status</th><th>description</th><th>content</th></tr>\n");
            for (status, response) in op["responses"].as_object().unwrap_or(&empty) {
                let content: Vec<String> = response["content"]
                    .as_object()
                    .unwrap_or(&empty)
                    .iter()
                    .map(|(media, c)| format!("<code>{}</code>{}", escape(media), schema_suffix(c)))
                    .collect();
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(status),
                    escape(text(response, "description")),
                    content.join("<br>"),
                );
            }
            h.push_str("</table>\n");
        }
    }
    h.push_str("<h2>Schemas</h2>\n");
    for (name, schema) in doc["components"]["schemas"].as_object().unwrap_or(&empty) {
        let _ = write!(
            h,
            "<h3 id=\"schema-{n}\">{n}</h3>\n{d}",
            n = escape(name),
            d = paragraph(text(schema, "description"))
        );
        if let Some(props) = schema.get("properties").and_then(Value::as_object) {
            let required: Vec<&str> =
                schema["required"].as_array().map(|r| r.iter().filter_map(Value::as_str).collect()).unwrap_or_default();
            h.push_str("<table><tr><th>field</th><th>type</th><th>description</th></tr>\n");
            for (field, p) in props {
                let _ = writeln!(
                    h,
                    "<tr><td><code>{}</code>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(field),
                    if required.contains(&field.as_str()) { " (required)" } else { "" },
                    escape(&type_of(p)),
                    escape(text(p, "description")),
                );
            }
            h.push_str("</table>\n");
        }
        if let Some(example) = schema.get("example") {
            let pretty = serde_json::to_string_pretty(example).unwrap_or_default();
            let _ = writeln!(h, "<p>Example:</p>\n<pre>{}</pre>", escape(&pretty));
        }
    }
    h.push_str("</body>\n</html>\n");
    h
}

/// `<p>text</p>`, or nothing for no text.
fn paragraph(text: &str) -> String {
    if text.is_empty() { String::new() } else { format!("<p>{}</p>\n", escape(text)) }
}

fn schema_suffix(content: &Value) -> String {
    match content.get("schema") {
        Some(schema) => format!(" — {}", escape(&type_of(schema))),
        None => String::new(),
    }
}
