//! The look page's HTTP server (tiny_http, one thread per request). It serves a fixed set of
//! routes and nothing from disk: the page (embedded in the binary), the image, the status
//! JSON, server-sent events, and two actions (set a parameter, save the EXR) handed to the
//! look loop. Every request is checked: a known route and method, a Host header naming this
//! server (so another site's page cannot reach it through DNS rebinding), for a post an Origin
//! header, if any, naming this server (so another site's page cannot post to it), a small JSON body
//! with known fields; anything else is refused with its reason.

use std::io::{Read, Write};
use std::net::SocketAddr;
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{Value, json};
use shadecut::look::driver::{Request, Shared};
use tiny_http::{Header, Method, Response, Server};

const PAGE: &str = include_str!("page.html");

/// The largest request body read (a parameter edit is a few dozen bytes).
const MAX_BODY: u64 = 16 << 10;

/// How long an action waits for the loop (it answers between passes, which are short).
const LOOP_REPLY: Duration = Duration::from_secs(30);

pub struct WebServer {
    server: Arc<Server>,
    pub addr: SocketAddr,
    allow_remote: bool,
}

/// Binds `addr`. An address other than a loopback one is refused unless `allow_remote`: the
/// page can change what the process renders and writes.
pub fn bind(addr: SocketAddr, allow_remote: bool) -> Result<WebServer, String> {
    if !addr.ip().is_loopback() && !allow_remote {
        return Err(format!("--bind {}: not a loopback address; the page controls this process, so it is served to this machine only unless --allow-remote is given", addr.ip()));
    }
    let server = Server::http(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
    let addr = server.server_addr().to_ip().ok_or_else(|| format!("cannot listen on {addr}: no IP address"))?;
    Ok(WebServer { server: Arc::new(server), addr, allow_remote })
}

impl WebServer {
    /// Serves requests on a thread of its own until [`WebServer::stop`].
    pub fn start(&self, shared: Arc<Shared>, loop_requests: Sender<Request>) -> std::thread::JoinHandle<()> {
        let server = self.server.clone();
        let (port, any_host) = (self.addr.port(), self.allow_remote);
        let requests = Arc::new(Mutex::new(loop_requests));
        std::thread::spawn(move || {
            for request in server.incoming_requests() {
                let (shared, requests) = (shared.clone(), requests.clone());
                std::thread::spawn(move || handle(request, port, any_host, &shared, &requests));
            }
        })
    }

    pub fn stop(&self) {
        self.server.unblock();
    }
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

fn json_response(code: u16, value: &Value) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_string(value.to_string()).with_status_code(code).with_header(header("Content-Type", "application/json")).with_header(header("Cache-Control", "no-store"))
}

fn refuse(request: tiny_http::Request, code: u16, why: &str) {
    let _ = request.respond(json_response(code, &json!({ "error": why })));
}

/// Whether the Host header names this server: `127.0.0.1:PORT`, `localhost:PORT` or `[::1]:PORT`
/// (any host is accepted when serving beyond localhost was asked for).
fn host_is_ours(request: &tiny_http::Request, port: u16) -> bool {
    let Some(host) = request.headers().iter().find(|h| h.field.equiv("Host")).map(|h| h.value.as_str().to_ascii_lowercase()) else { return false };
    ["127.0.0.1", "localhost", "[::1]"].iter().any(|name| host == format!("{name}:{port}"))
}

/// Whether a request's Origin header, if it has one, is this server's page.
fn origin_is_ours(request: &tiny_http::Request, port: u16) -> bool {
    match request.headers().iter().find(|h| h.field.equiv("Origin")) {
        None => true,
        Some(h) => ["127.0.0.1", "localhost", "[::1]"].iter().any(|name| h.value.as_str().eq_ignore_ascii_case(&format!("http://{name}:{port}"))),
    }
}

fn handle(mut request: tiny_http::Request, port: u16, any_host: bool, shared: &Shared, requests: &Mutex<Sender<Request>>) {
    let url = request.url().to_string();
    let (path, _query) = url.split_once('?').unwrap_or((&url, ""));
    if path.contains("..") || path.contains('\\') || path.contains("%") {
        return refuse(request, 400, "the path may not contain `..`, `\\` or escapes: nothing on disk is served");
    }
    if !any_host && !host_is_ours(&request, port) {
        return refuse(request, 403, "the Host header does not name this server");
    }
    let method = request.method().clone();
    // A page from another site may post to us (a "simple" request needs no permission): its
    // Origin header gives it away. Tools that send none are not browsers.
    if method == Method::Post && !any_host && !origin_is_ours(&request, port) {
        return refuse(request, 403, "the Origin header does not name this server");
    }
    match (&method, path) {
        (Method::Get, "/") => {
            let _ = request.respond(Response::from_string(PAGE).with_header(header("Content-Type", "text/html; charset=utf-8")));
        }
        (Method::Get, "/image.png") => {
            let png = shared.png();
            let response = Response::from_data(png.as_slice().to_vec()).with_header(header("Content-Type", "image/png")).with_header(header("Cache-Control", "no-store"));
            let _ = request.respond(response);
        }
        (Method::Get, "/status") => {
            let status = serde_json::to_value(shared.status()).unwrap_or(Value::Null);
            let _ = request.respond(json_response(200, &status));
        }
        (Method::Get, "/events") => events(request, shared),
        (Method::Post, "/param") => {
            let body = match read_body(&mut request) {
                Ok(b) => b,
                Err(why) => return refuse(request, 400, &why),
            };
            let (material, param, value) = match parse_param(&body) {
                Ok(p) => p,
                Err(why) => return refuse(request, 400, &why),
            };
            let (reply, answer) = mpsc::channel();
            let answer = ask(requests, Request::SetParam { material, param, value, reply }, &answer);
            let _ = match answer {
                Ok(()) => request.respond(json_response(200, &json!({ "ok": true }))),
                Err(why) => request.respond(json_response(400, &json!({ "error": why }))),
            };
        }
        (Method::Post, "/save") => {
            let (reply, answer) = mpsc::channel();
            let _ = match ask(requests, Request::SaveExr { reply }, &answer) {
                Ok(path) => request.respond(json_response(200, &json!({ "saved": path.display().to_string() }))),
                Err(why) => request.respond(json_response(409, &json!({ "error": why }))),
            };
        }
        (_, "/" | "/image.png" | "/status" | "/events" | "/param" | "/save") => refuse(request, 405, "method not allowed"),
        _ => refuse(request, 404, "no such page"),
    }
}

/// Sends `request` to the loop and waits for its answer.
fn ask<T>(requests: &Mutex<Sender<Request>>, request: Request, answer: &mpsc::Receiver<Result<T, String>>) -> Result<T, String> {
    requests.lock().unwrap_or_else(|e| e.into_inner()).send(request).map_err(|_| "the look loop has stopped".to_string())?;
    answer.recv_timeout(LOOP_REPLY).map_err(|_| "the look loop did not answer".to_string())?
}

fn read_body(request: &mut tiny_http::Request) -> Result<String, String> {
    if request.body_length().is_some_and(|n| n as u64 > MAX_BODY) {
        return Err(format!("the body is larger than {MAX_BODY} bytes"));
    }
    let mut body = String::new();
    request.as_reader().take(MAX_BODY + 1).read_to_string(&mut body).map_err(|e| format!("cannot read the body: {e}"))?;
    if body.len() as u64 > MAX_BODY {
        return Err(format!("the body is larger than {MAX_BODY} bytes"));
    }
    Ok(body)
}

/// `{"material": NAME, "param": NAME, "value": NUMBER or [NUMBERS]}`, numbers finite in f32.
fn parse_param(body: &str) -> Result<(String, String, Vec<f32>), String> {
    let v: Value = serde_json::from_str(body).map_err(|e| format!("the body is not JSON: {e}"))?;
    let object = v.as_object().ok_or("the body must be a JSON object")?;
    if let Some(k) = object.keys().find(|k| !["material", "param", "value"].contains(&k.as_str())) {
        return Err(format!("unknown field `{k}` (expected material, param, value)"));
    }
    let text = |k: &str| object.get(k).and_then(Value::as_str).map(str::to_string).ok_or(format!("`{k}` must be a string"));
    let number = |x: &Value| x.as_f64().map(|f| f as f32).filter(|f| f.is_finite()).ok_or("the values must be finite numbers".to_string());
    let value = match object.get("value") {
        Some(Value::Array(a)) => a.iter().map(number).collect::<Result<Vec<f32>, String>>()?,
        Some(x) => vec![number(x)?],
        None => return Err("`value` is missing".into()),
    };
    Ok((text("material")?, text("param")?, value))
}

/// Server-sent events: one `data: VERSION` line per new status, a comment every 15 s to keep
/// the connection open; ends when the page closes it.
fn events(request: tiny_http::Request, shared: &Shared) {
    let mut out = request.into_writer();
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: keep-alive\r\n\r\n";
    if out.write_all(head.as_bytes()).and_then(|_| out.flush()).is_err() {
        return;
    }
    let mut version = 0;
    loop {
        let status = shared.wait_newer(version, Duration::from_secs(15));
        let message = if status.version > version { format!("data: {}\n\n", status.version) } else { ": keep-alive\n\n".to_string() };
        version = status.version;
        if out.write_all(message.as_bytes()).and_then(|_| out.flush()).is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_bodies_are_checked() {
        assert_eq!(parse_param(r#"{"material":"m","param":"Kd","value":[0.1,0.2,0.3]}"#), Ok(("m".into(), "Kd".into(), vec![0.1, 0.2, 0.3])));
        assert_eq!(parse_param(r#"{"material":"m","param":"r","value":2}"#), Ok(("m".into(), "r".into(), vec![2.0])));
        assert!(parse_param(r#"{"material":"m","param":"r","value":1e300}"#).is_err(), "beyond f32");
        assert!(parse_param(r#"{"material":"m","param":"r","value":"x"}"#).is_err());
        assert!(parse_param(r#"{"material":"m","param":"r","value":1,"file":"/etc/passwd"}"#).is_err());
        assert!(parse_param("[1]").is_err());
    }

    #[test]
    fn a_bind_beyond_localhost_is_refused_unless_asked() {
        let e = bind("0.0.0.0:0".parse().expect("address"), false).err().expect("refused");
        assert!(e.contains("--allow-remote"), "{e}");
    }
}
