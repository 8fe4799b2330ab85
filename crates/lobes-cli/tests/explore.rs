//! `lobes explore`, run as a user would: it prints its URL, serves the page and the API there,
//! refuses a bad material argument before listening, and stops cleanly on Ctrl-C (SIGINT).

// The shared helpers: this file needs only `lobes` of them.
#[allow(dead_code)]
mod common;
use common::lobes;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};

fn get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    out
}

#[test]
fn explore_serves_its_url_and_stops_on_ctrl_c() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_lobes"))
        .args(["explore", "--no-open", "--port", "0", "satin"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    let url = line.split_whitespace().find(|w| w.starts_with("http://127.0.0.1:")).unwrap_or_else(|| panic!("{line}"));
    let addr = url.trim_start_matches("http://").trim_end_matches('/');
    let page = get(addr, "/");
    assert!(page.starts_with("HTTP/1.1 200") && page.contains("<title>lobes explore</title>"), "{page}");
    let session = get(addr, "/api/session");
    assert!(session.contains("\"source\":\"satin\""), "{session}");
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    let mut rest = String::new();
    stdout.read_to_string(&mut rest).unwrap();
    assert!(exit.success(), "{exit:?}");
    assert!(rest.contains("lobes explore: stopped"), "{rest}");
}

#[test]
fn explore_refuses_a_bad_material_before_listening() {
    let out = lobes(&["explore", "--no-open", "--port", "0", r#"{"model": "ward", "alpha_x": -1}"#]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("field `alpha_x`") && err.contains("allowed 1e-4 to 2"), "{err}");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("serving"));
}

#[test]
fn explore_says_when_it_cannot_listen() {
    let out = lobes(&["explore", "--no-open", "--host", "256.0.0.1", "--port", "0"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot listen on 256.0.0.1:0"), "{err}");
}
