//! What the browser tests and the page benchmark share: a server on a free port and a page of the
//! explorer in headless Chromium (WebGL 2 on SwiftShader), driven through the DevTools protocol.
//! Each test binary that includes it uses a part.
#![allow(dead_code)]

use headless_chrome::protocol::cdp::Page::CaptureScreenshotFormatOption;
use headless_chrome::protocol::cdp::Runtime;
use headless_chrome::{Browser, LaunchOptions, Tab};
use serde_json::Value;
use std::ffi::OsStr;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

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

/// A page of the explorer at `addr` (with `hash` as its URL state), its console errors and
/// uncaught exceptions collected.
pub struct Page {
    _browser: Browser,
    tab: Arc<Tab>,
    errors: Arc<Mutex<Vec<String>>>,
}

pub fn open(addr: SocketAddr, hash: &str) -> Page {
    let args: Vec<&OsStr> = [
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist",
        "--no-first-run",
        "--disable-extensions",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    let opts = LaunchOptions::default_builder()
        .path(Some(chromium()))
        .sandbox(false)
        .window_size(Some((1400, 1200)))
        .idle_browser_timeout(Duration::from_secs(900))
        .args(args)
        .build()
        .unwrap();
    let browser = Browser::new(opts).unwrap_or_else(|e| panic!("chromium did not start: {e}"));
    let tab = browser.new_tab().unwrap();
    tab.set_default_timeout(Duration::from_secs(300));
    let errors = Arc::new(Mutex::new(Vec::new()));
    let sink = errors.clone();
    tab.enable_runtime().unwrap();
    tab.add_event_listener(Arc::new(move |e: &headless_chrome::protocol::cdp::types::Event| {
        use headless_chrome::protocol::cdp::types::Event;
        match e {
            Event::RuntimeConsoleAPICalled(c) if c.params.Type == Runtime::ConsoleAPICalledEventTypeOption::Error => {
                let text: Vec<String> = c.params.args.iter().map(|a| format!("{:?}", a.value)).collect();
                sink.lock().unwrap().push(format!("console.error: {}", text.join(" ")));
            }
            Event::RuntimeExceptionThrown(x) => {
                let d = &x.params.exception_details;
                let what = d.exception.as_ref().and_then(|o| o.description.clone()).unwrap_or_else(|| d.text.clone());
                sink.lock().unwrap().push(format!("exception: {what}"));
            }
            _ => {}
        }
    }))
    .unwrap();
    tab.navigate_to(&format!("http://{addr}/{hash}")).unwrap();
    tab.wait_until_navigated().unwrap();
    let page = Page { _browser: browser, tab, errors };
    page.eval("await window.lobesExplore.ready; await window.lobesExplore.settled(); return null;");
    page
}

impl Page {
    /// Runs `body` (the statements of an async function) in the page and returns its value,
    /// passed through JSON.
    pub fn eval(&self, body: &str) -> Value {
        let expr = format!("(async () => JSON.stringify(await (async () => {{ {body} }})()))()");
        let r = self
            .tab
            .call_method(Runtime::Evaluate {
                expression: expr,
                return_by_value: Some(true),
                await_promise: Some(true),
                generate_preview: None,
                silent: None,
                include_command_line_api: None,
                user_gesture: None,
                object_group: None,
                context_id: None,
                throw_on_side_effect: None,
                timeout: None,
                disable_breaks: None,
                repl_mode: None,
                allow_unsafe_eval_blocked_by_csp: None,
                unique_context_id: None,
                serialization_options: None,
            })
            .unwrap_or_else(|e| panic!("evaluating {body:?}: {e}"));
        if let Some(d) = r.exception_details {
            let what = d.exception.and_then(|o| o.description).unwrap_or(d.text);
            panic!("evaluating {body:?} threw: {what}; page errors {:?}", self.errors());
        }
        match r.result.value {
            Some(Value::String(s)) => serde_json::from_str(&s).unwrap(),
            other => panic!("evaluating {body:?}: no value ({other:?}); page errors {:?}", self.errors()),
        }
    }

    pub fn errors(&self) -> Vec<String> {
        self.errors.lock().unwrap().clone()
    }

    pub fn screenshot(&self, name: &str) {
        let Some(dir) = std::env::var_os("LOBES_EXPLORE_SHOTS") else { return };
        let png = self.tab.capture_screenshot(CaptureScreenshotFormatOption::Png, None, None, true).unwrap();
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
