//! The page's files, embedded in the binary at build time (`web/`): the explorer works with no
//! internet and serves nothing from the file system.

use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

/// Name, media type and contents of every served file.
const FILES: &[(&str, &str, &str)] = &[
    ("index.html", "text/html; charset=utf-8", include_str!("../web/index.html")),
    ("explore.js", "text/javascript; charset=utf-8", include_str!("../web/explore.js")),
    ("style.css", "text/css; charset=utf-8", include_str!("../web/style.css")),
];

fn serve(name: &str) -> Response {
    match FILES.iter().find(|(n, _, _)| *n == name) {
        Some((_, mime, body)) => (
            [
                (header::CONTENT_TYPE, *mime),
                (header::CACHE_CONTROL, "no-cache"),
                (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            ],
            *body,
        )
            .into_response(),
        None => not_found_response(),
    }
}

fn not_found_response() -> Response {
    let body = serde_json::json!({ "error": { "text": "no such page or API route", "message": "no such page or API route", "origin": "request", "field": "path" } });
    (StatusCode::NOT_FOUND, axum::Json(body)).into_response()
}

pub async fn index() -> Response {
    serve("index.html")
}

pub async fn file(Path(name): Path<String>) -> Response {
    serve(&name)
}

pub async fn not_found() -> Response {
    not_found_response()
}
