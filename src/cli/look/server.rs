//! The look page's HTTP server. It serves a fixed set of routes and nothing from disk: the
//! page (embedded in the binary), the image, the status JSON, the scene's shader sources (as
//! the look loop read them: no path comes from the request), server-sent events, and four
//! actions (set a parameter, move the camera, set the preview's exposure, show an AOV, choose the
//! integrator, save the EXR) handed to
//! the look loop. Every request is checked:
//! its size and time ([`http`]), its Host and Origin ([`guard`]), a known route and method, a
//! small JSON body with known fields; anything else is refused with its reason.
//!
//! A connection has a thread of its own and carries one request. Connections are capped
//! ([`Limits`]; one more is answered 503 at once), and at most half of them may be event
//! streams, so that open pages cannot take every place from the API. An action the loop does
//! not take within the loop timeout is withdrawn (503), never applied later.

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use shadecut::look::View;
use shadecut::look::driver::{Claim, Image, Request, Requests, Shared};
use shadecut::render::film::Aov;
use shadecut::render::scene::IntegratorKind;

use super::guard::Guard;
use super::http::{self, Refusal, Unread};

const PAGE: &str = include_str!("page.html");

/// How long an idle event stream waits between checks that its page is still there.
const STREAM_CHECK: Duration = Duration::from_secs(1);

/// How often an idle event stream sends a comment, which keeps proxies from closing it.
const KEEP_ALIVE: Duration = Duration::from_secs(15);

/// The most a refused or answered client's remaining bytes are waited for before closing.
const DRAIN_TIME: Duration = Duration::from_secs(1);

/// The server's caps and timeouts.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Open connections at most (event streams included, at most half of them).
    pub max_connections: usize,
    /// The time a client has to send its whole request, and to take each write of a reply.
    pub client_timeout: Duration,
    /// How long an action waits for the loop (which answers between passes) before it is
    /// withdrawn.
    pub loop_timeout: Duration,
}

impl Limits {
    /// The defaults (32 connections, 10 s for a client, 30 s for the loop), each overridden
    /// by its environment variable; tests shorten them.
    pub fn from_env() -> Result<Limits, String> {
        let max_connections = from_env("SHADECUT_LOOK_MAX_CONNECTIONS", 32, 2..=100_000)? as usize;
        let day = 86_400_000;
        let client_timeout = Duration::from_millis(from_env("SHADECUT_LOOK_CLIENT_TIMEOUT_MS", 10_000, 1..=day)?);
        let loop_timeout = Duration::from_millis(from_env("SHADECUT_LOOK_LOOP_TIMEOUT_MS", 30_000, 1..=day)?);
        Ok(Limits { max_connections, client_timeout, loop_timeout })
    }
}

fn from_env(name: &str, default: u64, range: std::ops::RangeInclusive<u64>) -> Result<u64, String> {
    let Some(text) = std::env::var_os(name) else { return Ok(default) };
    let text = text.to_string_lossy();
    text.trim().parse().ok().filter(|n| range.contains(n)).ok_or_else(|| format!("{name}={text}: expected a whole number from {} to {}", range.start(), range.end()))
}

/// Open places with a cap; a [`Place`] gives its place back when dropped.
struct Gate {
    open: Arc<AtomicUsize>,
    cap: usize,
}

struct Place(Arc<AtomicUsize>);

impl Gate {
    fn new(cap: usize) -> Gate {
        Gate { open: Arc::new(AtomicUsize::new(0)), cap }
    }

    fn enter(&self) -> Option<Place> {
        self.open.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| (n < self.cap).then_some(n + 1)).ok().map(|_| Place(self.open.clone()))
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

pub struct WebServer {
    listener: TcpListener,
    pub addr: SocketAddr,
    allow_remote: bool,
    limits: Limits,
    stopping: Arc<AtomicBool>,
}

/// Binds `addr`. An address other than a loopback one is refused unless `allow_remote`: the
/// page can change what the process renders and writes.
pub fn bind(addr: SocketAddr, allow_remote: bool, limits: Limits) -> Result<WebServer, String> {
    if !addr.ip().is_loopback() && !allow_remote {
        return Err(format!("--bind {}: not a loopback address; the page controls this process, so it is served to this machine only unless --allow-remote is given", addr.ip()));
    }
    let listener = TcpListener::bind(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| format!("cannot listen on {addr}: {e}"))?;
    Ok(WebServer { listener, addr, allow_remote, limits, stopping: Arc::new(AtomicBool::new(false)) })
}

/// What every connection's thread shares.
struct Context {
    shared: Arc<Shared>,
    requests: Requests,
    guard: Guard,
    limits: Limits,
    connections: Gate,
    streams: Gate,
}

impl WebServer {
    /// Serves requests on a thread of its own until [`WebServer::stop`].
    pub fn start(&self, shared: Arc<Shared>, loop_requests: Requests) -> Result<std::thread::JoinHandle<()>, String> {
        let listener = self.listener.try_clone().map_err(|e| format!("cannot serve {}: {e}", self.addr))?;
        let limits = self.limits;
        let cx = Arc::new(Context {
            shared,
            requests: loop_requests,
            guard: Guard { port: self.addr.port(), any_host: self.allow_remote },
            limits,
            connections: Gate::new(limits.max_connections),
            streams: Gate::new(limits.max_connections / 2),
        });
        let stopping = self.stopping.clone();
        Ok(std::thread::spawn(move || accept(&listener, &cx, &stopping)))
    }

    /// Ends the accepting thread (waking it with a connection of our own); streams and
    /// requests under way end with the process.
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        let mut wake = self.addr;
        if wake.ip().is_unspecified() {
            wake.set_ip(if wake.is_ipv4() { std::net::Ipv4Addr::LOCALHOST.into() } else { std::net::Ipv6Addr::LOCALHOST.into() });
        }
        let _ = TcpStream::connect_timeout(&wake, Duration::from_secs(1));
    }
}

fn accept(listener: &TcpListener, cx: &Arc<Context>, stopping: &AtomicBool) {
    for stream in listener.incoming() {
        if stopping.load(Ordering::SeqCst) {
            return;
        }
        let Ok(stream) = stream else {
            // Out of descriptors, say: wait for some to close rather than spin.
            std::thread::sleep(Duration::from_millis(10));
            continue;
        };
        let Some(place) = cx.connections.enter() else {
            // The send buffer of a new connection is empty: this write does not wait.
            let _ = stream.set_write_timeout(Some(Duration::from_millis(100)));
            refuse_and_close(stream, &Refusal::new(503, format!("too many connections ({} open); try again later", cx.limits.max_connections)), Duration::ZERO);
            continue;
        };
        let cx = cx.clone();
        let _ = std::thread::Builder::new().name("look-http".into()).spawn(move || {
            let _place = place;
            serve(stream, &cx);
        });
    }
}

fn refuse_and_close(mut stream: TcpStream, refusal: &Refusal, drain: Duration) {
    let _ = http::reply(&mut stream, refusal.code, "application/json", json!({ "error": refusal.why }).to_string().as_bytes());
    http::close(stream, drain);
}

/// A route's answer.
enum Reply {
    Page,
    Png(Image),
    Json(u16, Value),
    Events(Place),
}

fn serve(mut stream: TcpStream, cx: &Context) {
    let drain = DRAIN_TIME.min(cx.limits.client_timeout);
    if stream.set_write_timeout(Some(cx.limits.client_timeout)).is_err() {
        return;
    }
    let deadline = Instant::now() + cx.limits.client_timeout;
    let request = match http::read_request(&mut stream, deadline) {
        Ok(r) => r,
        Err(Unread::Gone) => return,
        Err(Unread::Refused(r)) => return refuse_and_close(stream, &r, drain),
    };
    let written = match route(&request, cx) {
        Err(r) => return refuse_and_close(stream, &r, drain),
        Ok(Reply::Events(place)) => return events(stream, &cx.shared, place),
        Ok(Reply::Page) => http::reply(&mut stream, 200, "text/html; charset=utf-8", PAGE.as_bytes()),
        Ok(Reply::Png(Ok(png))) => http::reply(&mut stream, 200, "image/png", &png),
        // The loop logged it when it happened (`error:` on the terminal).
        Ok(Reply::Png(Err(why))) => http::reply(&mut stream, 500, "text/plain; charset=utf-8", format!("{why}\n").as_bytes()),
        Ok(Reply::Json(code, value)) => http::reply(&mut stream, code, "application/json", value.to_string().as_bytes()),
    };
    if written.is_ok() {
        http::close(stream, drain);
    }
}

fn route(request: &http::Request, cx: &Context) -> Result<Reply, Refusal> {
    let path = request.path();
    if path.contains("..") || path.contains('\\') || path.contains('%') {
        return Err(Refusal::new(400, "the path may not contain `..`, `\\` or escapes: nothing on disk is served"));
    }
    cx.guard.check(request)?;
    let loop_refusal = |why: String, code: u16| Reply::Json(code, json!({ "error": why }));
    Ok(match (request.method.as_str(), path) {
        ("GET", "/") => Reply::Page,
        ("GET", "/image.png") => Reply::Png(cx.shared.png()),
        ("GET", "/status") => Reply::Json(200, serde_json::to_value(cx.shared.status()).unwrap_or(Value::Null)),
        ("GET", "/sources") => Reply::Json(200, json!({ "files": serde_json::to_value(&*cx.shared.sources()).unwrap_or(Value::Null) })),
        ("GET", "/events") => {
            let streams = cx.streams.cap;
            Reply::Events(cx.streams.enter().ok_or_else(|| Refusal::new(503, format!("too many event streams ({streams} open); close a page of this server")))?)
        }
        ("POST", "/param") => action(request, cx, parse_param, |(material, param, value), claim, reply| Request::SetParam { material, param, value, claim, reply })?,
        ("POST", "/view") => action(request, cx, parse_view, |view, claim, reply| Request::SetView { view, claim, reply })?,
        ("POST", "/exposure") => action(request, cx, parse_exposure, |stops, claim, reply| Request::SetExposure { stops, claim, reply })?,
        ("POST", "/aov") => action(request, cx, parse_aov, |aov, claim, reply| Request::ShowAov { aov, claim, reply })?,
        ("POST", "/integrator") => action(request, cx, parse_integrator, |kind, claim, reply| Request::SetIntegrator { kind, claim, reply })?,
        ("POST", "/save") => match ask(cx, |claim, reply| Request::SaveExr { claim, reply })? {
            Ok(path) => Reply::Json(200, json!({ "saved": path.display().to_string() })),
            Err(why) => loop_refusal(why, 409),
        },
        (_, "/" | "/image.png" | "/status" | "/sources" | "/events" | "/param" | "/view" | "/exposure" | "/aov" | "/integrator" | "/save") => return Err(Refusal::new(405, "method not allowed")),
        _ => return Err(Refusal::new(404, "no such page")),
    })
}

/// An action with a JSON body: parsed by `parse` (a 400 with why if it does not), asked of the
/// loop as `make` makes it, answered `{"ok": true}` or 400 with the loop's reason.
fn action<V>(request: &http::Request, cx: &Context, parse: fn(&str) -> Result<V, String>, make: impl FnOnce(V, Claim, Sender<Result<(), String>>) -> Request) -> Result<Reply, Refusal> {
    let body = std::str::from_utf8(&request.body).map_err(|_| Refusal::new(400, "the body is not UTF-8"))?;
    let value = parse(body).map_err(|why| Refusal::new(400, why))?;
    Ok(match ask(cx, |claim, reply| make(value, claim, reply))? {
        Ok(()) => Reply::Json(200, json!({ "ok": true })),
        Err(why) => Reply::Json(400, json!({ "error": why })),
    })
}

/// Sends the loop a request and waits up to the loop timeout for its answer. A request the
/// loop has not taken by then is withdrawn: the loop drops it, so the client's refusal is the
/// whole story. One the loop took as the wait ended has its answer on the way.
fn ask<T>(cx: &Context, make: impl FnOnce(Claim, Sender<Result<T, String>>) -> Request) -> Result<Result<T, String>, Refusal> {
    let stopped = || Refusal::new(503, "the look loop has stopped");
    let claim = Claim::default();
    let (reply, answer) = mpsc::channel();
    cx.requests.send(make(claim.clone(), reply)).map_err(|_| stopped())?;
    match answer.recv_timeout(cx.limits.loop_timeout) {
        Ok(result) => Ok(result),
        Err(RecvTimeoutError::Timeout) if claim.take() => {
            Err(Refusal::new(503, format!("the look loop did not take the request within {} ms (a pass or a reload is under way), so it was withdrawn and not applied; send it again", cx.limits.loop_timeout.as_millis())))
        }
        Err(RecvTimeoutError::Timeout) => answer.recv().map_err(|_| stopped()),
        Err(RecvTimeoutError::Disconnected) => Err(stopped()),
    }
}

/// The body as a JSON object with only the fields `allowed`.
fn json_object(body: &str, allowed: &[&str]) -> Result<serde_json::Map<String, Value>, String> {
    let Value::Object(object) = serde_json::from_str(body).map_err(|e| format!("the body is not JSON: {e}"))? else { return Err("the body must be a JSON object".into()) };
    if let Some(k) = object.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(format!("unknown field `{k}` (expected {})", allowed.join(", ")));
    }
    Ok(object)
}

/// `{"position": [x, y, z], "look_at": [x, y, z], "up": [x, y, z]}`, finite in f32, or
/// `{"reset": true}` for the scene file's camera.
fn parse_view(body: &str) -> Result<Option<View>, String> {
    let object = json_object(body, &["position", "look_at", "up", "reset"])?;
    if object.get("reset") == Some(&Value::Bool(true)) && object.len() == 1 {
        return Ok(None);
    }
    let vector = |k: &str| -> Result<glam::Vec3, String> {
        let a = object.get(k).and_then(Value::as_array).filter(|a| a.len() == 3).ok_or(format!("`{k}` must be three numbers"))?;
        let c: Vec<f32> = a.iter().map(|x| x.as_f64().map(|f| f as f32).filter(|f| f.is_finite())).collect::<Option<_>>().ok_or(format!("`{k}` must be finite numbers"))?;
        Ok(glam::Vec3::new(c[0], c[1], c[2]))
    };
    Ok(Some(View { position: vector("position")?, look_at: vector("look_at")?, up: vector("up")? }))
}

/// `{"stops": NUMBER}`, finite.
fn parse_exposure(body: &str) -> Result<f32, String> {
    let object = json_object(body, &["stops"])?;
    object.get("stops").and_then(Value::as_f64).map(|f| f as f32).filter(|f| f.is_finite()).ok_or_else(|| "`stops` must be a finite number".to_string())
}

/// `{"aov": "image" | "albedo" | "normal" | "position" | "depth" | "nan" | "cutsize"}`.
fn parse_aov(body: &str) -> Result<Option<Aov>, String> {
    let object = json_object(body, &["aov"])?;
    let name = object.get("aov").and_then(Value::as_str).ok_or("`aov` must be a string")?;
    if name == "image" {
        return Ok(None);
    }
    Aov::parse(name).map(Some).ok_or_else(|| format!("unknown AOV `{name}` (expected image, {})", Aov::ALL.map(Aov::name).join(", ")))
}

/// `{"integrator": "path" | "brute" | "lightcuts" | "mdlc" | "photon"}`.
fn parse_integrator(body: &str) -> Result<IntegratorKind, String> {
    let object = json_object(body, &["integrator"])?;
    let name = object.get("integrator").and_then(Value::as_str).ok_or("`integrator` must be a string")?;
    super::super::render::parse_integrator(name)
}

/// `{"material": NAME, "param": NAME, "value": NUMBER or [NUMBERS]}`, numbers finite in f32.
fn parse_param(body: &str) -> Result<(String, String, Vec<f32>), String> {
    let object = json_object(body, &["material", "param", "value"])?;
    let text = |k: &str| object.get(k).and_then(Value::as_str).map(str::to_string).ok_or(format!("`{k}` must be a string"));
    let number = |x: &Value| x.as_f64().map(|f| f as f32).filter(|f| f.is_finite()).ok_or("the values must be finite numbers".to_string());
    let value = match object.get("value") {
        Some(Value::Array(a)) => a.iter().map(number).collect::<Result<Vec<f32>, String>>()?,
        Some(x) => vec![number(x)?],
        None => return Err("`value` is missing".into()),
    };
    Ok((text("material")?, text("param")?, value))
}

/// Server-sent events: one `data: VERSION` line per new status, a comment when idle for
/// [`KEEP_ALIVE`]; ends when the page closes it (seen within [`STREAM_CHECK`], so that its
/// place is soon free) or stops taking what is written (the write timeout).
fn events(mut stream: TcpStream, shared: &Shared, _place: Place) {
    if !send(&mut stream, &http::head(200, "text/event-stream", None)) {
        return;
    }
    let (mut version, mut last_sent) = (0, Instant::now());
    loop {
        let status = shared.wait_newer(version, STREAM_CHECK);
        let message = if status.version > version {
            format!("data: {}\n\n", status.version)
        } else if last_sent.elapsed() >= KEEP_ALIVE {
            ": keep-alive\n\n".to_string()
        } else {
            String::new()
        };
        version = status.version;
        if !message.is_empty() {
            if !send(&mut stream, &message) {
                return;
            }
            last_sent = Instant::now();
        }
        if peer_closed(&stream) {
            return;
        }
    }
}

fn send(stream: &mut TcpStream, text: &str) -> bool {
    use std::io::Write;
    stream.write_all(text.as_bytes()).and_then(|_| stream.flush()).is_ok()
}

/// Whether the client has closed its side (a read would end); what it sent is left unread.
fn peer_closed(stream: &TcpStream) -> bool {
    if stream.set_nonblocking(true).is_err() {
        return true;
    }
    let closed = match stream.peek(&mut [0u8; 1]) {
        Ok(0) => true,
        Ok(_) => false,
        Err(e) => e.kind() != std::io::ErrorKind::WouldBlock,
    };
    closed || stream.set_nonblocking(false).is_err()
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
        let limits = Limits { max_connections: 2, client_timeout: Duration::from_secs(1), loop_timeout: Duration::from_secs(1) };
        let e = bind("0.0.0.0:0".parse().expect("address"), false, limits).err().expect("refused");
        assert!(e.contains("--allow-remote"), "{e}");
    }

    #[test]
    fn a_gate_gives_its_places_back() {
        let gate = Gate::new(2);
        let (a, _b) = (gate.enter().expect("a place"), gate.enter().expect("a second"));
        assert!(gate.enter().is_none(), "full");
        drop(a);
        assert!(gate.enter().is_some(), "one given back");
    }
}
