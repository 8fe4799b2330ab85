//! What the browser tests and the page benchmark share: a server on a free port and a page of the
//! explorer in headless Chromium (WebGL 2 on SwiftShader), driven through the DevTools protocol.
//! Each test binary that includes it uses a part.
//!
//! The DevTools client is the few commands the tests send (`Runtime.evaluate`,
//! `Page.navigate`, `Page.captureScreenshot`) as JSON over a WebSocket (tungstenite), written
//! here rather than taken from the headless_chrome crate: that crate and the TLS stack its build
//! pulls in took about 250 s of a cold build's 1600 s of compile time, over a sixth of what CI
//! spends compiling, for these three commands.
#![allow(dead_code)]

use base64::Engine;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// A server for `materials` on a free port, serving from a thread of its own for the rest of the
/// process.
pub fn server(materials: &[&str]) -> SocketAddr {
    let sources: Vec<String> = materials.iter().map(|s| s.to_string()).collect();
    let state = Arc::new(lobes_explore::State::new(&sources).unwrap_or_else(|e| panic!("{e}")));
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            tx.send(listener.local_addr().unwrap()).unwrap();
            lobes_explore::serve(listener, state, std::future::pending()).await.unwrap();
        });
    });
    rx.recv().unwrap()
}

fn chromium() -> std::path::PathBuf {
    if let Some(p) = std::env::var_os("LOBES_BROWSER") {
        return p.into();
    }
    for p in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if std::path::Path::new(p).exists() {
            return p.into();
        }
    }
    panic!("no chromium found: scripts/setup.sh installs Debian's chromium (or set LOBES_BROWSER)");
}

/// The longest any one DevTools command may take (a fit run from the page takes seconds on
/// SwiftShader; the first shader compilation longer).
const COMMAND_TIMEOUT: Duration = Duration::from_secs(300);

/// The largest DevTools message taken: a page's answers are tens of megabytes at most.
const MAX_MESSAGE: usize = 256 << 20;

/// The connection to one page: the socket, the next command id, and what its events reported.
struct Connection {
    ws: WebSocket<TcpStream>,
    next_id: u64,
    /// Console errors and uncaught exceptions, in order.
    errors: Vec<String>,
    /// Whether `Page.loadEventFired` came since the last navigation began.
    loaded: bool,
}

impl Connection {
    /// Reads one message: a command's answer (returned with its id), or an event (recorded).
    fn read(&mut self) -> Option<(u64, Value)> {
        let msg = self.ws.read().unwrap_or_else(|e| panic!("the DevTools connection failed: {e}"));
        let Message::Text(text) = msg else { return None };
        let v: Value = serde_json::from_str(text.as_str()).unwrap();
        if let Some(id) = v.get("id").and_then(Value::as_u64) {
            return Some((id, v));
        }
        let params = &v["params"];
        match v["method"].as_str() {
            Some("Runtime.consoleAPICalled") if params["type"] == "error" => {
                let args: Vec<String> = params["args"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|a| a.get("value").or(a.get("description")).map_or_else(|| a.to_string(), Value::to_string))
                    .collect();
                self.errors.push(format!("console.error: {}", args.join(" ")));
            }
            Some("Runtime.exceptionThrown") => {
                let d = &params["exceptionDetails"];
                let what = d["exception"]["description"].as_str().or(d["text"].as_str()).unwrap_or("?");
                self.errors.push(format!("exception: {what}"));
            }
            Some("Page.loadEventFired") => self.loaded = true,
            _ => {}
        }
        None
    }

    /// Sends `method` with `params` and returns its result, recording the events that come first.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let text = json!({ "id": id, "method": method, "params": params }).to_string();
        self.ws.send(Message::text(text)).unwrap_or_else(|e| panic!("sending {method}: {e}"));
        loop {
            if let Some((got, v)) = self.read()
                && got == id
            {
                if let Some(e) = v.get("error") {
                    panic!("{method} failed: {e}");
                }
                return v["result"].clone();
            }
        }
    }
}

/// A page of the explorer at `addr` (with `hash` as its URL state) in a Chromium of its own, its
/// console errors and uncaught exceptions collected.
pub struct Page {
    browser: Child,
    profile: std::path::PathBuf,
    conn: Mutex<Connection>,
}

impl Drop for Page {
    fn drop(&mut self) {
        let _ = self.browser.kill();
        let _ = self.browser.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

pub fn open(addr: SocketAddr, hash: &str) -> Page {
    static PROFILES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = PROFILES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let profile = std::env::temp_dir().join(format!("lobes-browser-test-{}-{n}", std::process::id()));
    let mut browser = Command::new(chromium())
        .args([
            "--headless",
            // A free port, which Chromium prints on stderr.
            "--remote-debugging-port=0",
            &format!("--user-data-dir={}", profile.display()),
            // Containers run as root without the kernel features of Chromium's sandbox.
            "--no-sandbox",
            "--window-size=1400,1200",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--ignore-gpu-blocklist",
            // Screenshots in sRGB whatever the machine's display profile.
            "--force-color-profile=srgb",
            // Docker's /dev/shm is 64 MB; the renderer's shared memory goes to /tmp instead.
            "--disable-dev-shm-usage",
            // The page's timers and frames at full rate though no window is visible.
            "--disable-background-timer-throttling",
            "--disable-renderer-backgrounding",
            "--disable-backgrounding-occluded-windows",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-sync",
            "about:blank",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("chromium did not start: {e}"));
    // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID"
    let mut stderr = BufReader::new(browser.stderr.take().unwrap());
    let port = loop {
        let mut line = String::new();
        if stderr.read_line(&mut line).unwrap() == 0 {
            panic!("chromium exited before it opened its DevTools port");
        }
        if let Some(rest) = line.trim().strip_prefix("DevTools listening on ws://127.0.0.1:") {
            break rest.split('/').next().unwrap().parse::<u16>().unwrap();
        }
    };
    // Keep draining stderr so that Chromium never blocks writing to it.
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let devtools = SocketAddr::from(([127, 0, 0, 1], port));
    // The tab Chromium opened on about:blank.
    let targets = devtools_json(devtools, "/json/list");
    let page = targets.as_array().into_iter().flatten().find(|t| t["type"] == "page").expect("Chromium opened a page");
    let url = page["webSocketDebuggerUrl"].as_str().unwrap().to_string();
    let stream = TcpStream::connect(devtools).unwrap();
    stream.set_read_timeout(Some(COMMAND_TIMEOUT)).unwrap();
    // Chromium sends a large result as one frame: a studio view's pixels passed back as JSON
    // come to 18 MB, over tungstenite's default 16 MiB frame.
    let config = WebSocketConfig::default().max_frame_size(Some(MAX_MESSAGE)).max_message_size(Some(MAX_MESSAGE));
    let (ws, _) = tungstenite::client::client_with_config(url.as_str(), stream, Some(config))
        .unwrap_or_else(|e| panic!("DevTools WebSocket: {e}"));
    let mut conn = Connection { ws, next_id: 0, errors: Vec::new(), loaded: false };
    conn.call("Runtime.enable", json!({}));
    conn.call("Page.enable", json!({}));
    conn.loaded = false;
    let nav = conn.call("Page.navigate", json!({ "url": format!("http://{addr}/{hash}") }));
    assert!(nav.get("errorText").is_none(), "navigating to the page: {nav}");
    while !conn.loaded {
        conn.read();
    }
    let page = Page { browser, profile, conn: Mutex::new(conn) };
    page.eval("await window.lobesExplore.ready; await window.lobesExplore.settled(); return null;");
    page
}

/// GET `path` from Chromium's DevTools HTTP endpoint, as JSON. Chromium keeps the connection
/// open after answering, so the body is read by its Content-Length rather than to the end.
fn devtools_json(devtools: SocketAddr, path: &str) -> Value {
    let mut s = TcpStream::connect(devtools).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {devtools}\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let mut length = None;
    loop {
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':')
            && k.eq_ignore_ascii_case("content-length")
        {
            length = v.trim().parse::<usize>().ok();
        }
    }
    let mut body = vec![0; length.unwrap_or_else(|| panic!("DevTools {path}: no Content-Length"))];
    r.read_exact(&mut body).unwrap();
    serde_json::from_slice(&body).unwrap_or_else(|e| panic!("DevTools {path}: {e}"))
}

impl Page {
    fn conn(&self) -> std::sync::MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Runs `body` (the statements of an async function) in the page and returns its value,
    /// passed through JSON.
    pub fn eval(&self, body: &str) -> Value {
        let expr = format!("(async () => JSON.stringify(await (async () => {{ {body} }})()))()");
        let r = self
            .conn()
            .call("Runtime.evaluate", json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }));
        if let Some(d) = r.get("exceptionDetails") {
            let what = d["exception"]["description"].as_str().or(d["text"].as_str()).unwrap_or("?").to_string();
            panic!("evaluating {body:?} threw: {what}; page errors {:?}", self.errors());
        }
        match &r["result"]["value"] {
            Value::String(s) => serde_json::from_str(s).unwrap(),
            other => panic!("evaluating {body:?}: no value ({other:?}); page errors {:?}", self.errors()),
        }
    }

    /// The console errors and exceptions so far (after a round trip, so that every event the
    /// page sent before it has been read).
    pub fn errors(&self) -> Vec<String> {
        let mut conn = self.conn();
        conn.call("Runtime.evaluate", json!({ "expression": "0" }));
        conn.errors.clone()
    }

    pub fn screenshot(&self, name: &str) {
        let Some(dir) = std::env::var_os("LOBES_EXPLORE_SHOTS") else { return };
        let r = self.conn().call("Page.captureScreenshot", json!({ "format": "png", "captureBeyondViewport": true }));
        let png = base64::engine::general_purpose::STANDARD.decode(r["data"].as_str().unwrap()).unwrap();
        let path = std::path::Path::new(&dir).join(name);
        lobes::io::write_bytes_atomic(&path, &png).unwrap();
    }
}

/// Sends raw bytes and returns (status, body); `hang_up` closes the sending side after them (the
/// server then drops a request it has not read whole). A hand-written HTTP/1.1 exchange rather
/// than a client library: the malformed-request test needs to send bytes no client would.
pub fn raw(addr: SocketAddr, request: &[u8], hang_up: bool) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    // The server may answer and close before it has read everything (a refused large body).
    let _ = s.write_all(request);
    if hang_up {
        let _ = s.shutdown(std::net::Shutdown::Write);
    }
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out);
    let status = text.split(' ').nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    let body = match out.windows(4).position(|w| w == b"\r\n\r\n") {
        Some(i) => out[i + 4..].to_vec(),
        None => Vec::new(),
    };
    (status, body)
}

pub fn request(addr: SocketAddr, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let mut r = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    r.extend_from_slice(body);
    raw(addr, &r, false)
}
