//! `shadecut look` end to end, on temporary copies of a small scene: the page's HTTP API
//! (image, status, parameters, save) while shader, texture and scene files are saved the way
//! editors save them (a new file renamed over the old); `--no-web`; the refusals (a bind
//! beyond localhost, paths outside the fixed routes, bad parameter values, another site's
//! page, with --allow-remote too); the server's limits (heads and bodies over their caps, slow
//! and malformed requests, connections and event streams over their caps, an edit whose
//! answer timed out); and the page itself in headless Chromium, driven over the DevTools
//! protocol.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;

/// The deadline of every wait: generous for a loaded 2-core machine; the waits end as soon as
/// their condition holds.
const DEADLINE: Duration = Duration::from_secs(60);

const SHADER: &str = "color look(color Kd = color(0.6), float gain = 1)\n{\n    return Kd * gain * max(dot(N, L), 0) / PI;\n}\n";

/// The same shader, darker: a different image.
const SHADER_DARKER: &str = "color look(color Kd = color(0.6), float gain = 1)\n{\n    return 0.25 * Kd * gain * max(dot(N, L), 0) / PI;\n}\n";

/// A syntax error on line 3.
const SHADER_BROKEN: &str = "color look(color Kd = color(0.6), float gain = 1)\n{\n    return Kd * * gain;\n}\n";

/// Waits until `f` gives a value, polling; panics naming `what` at the deadline.
fn poll<T>(what: &str, f: impl FnMut() -> Option<T>) -> T {
    poll_within(DEADLINE, what, f)
}

/// [`poll`] with a deadline of its own.
fn poll_within<T>(deadline: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < deadline, "{what}: not within {} s", deadline.as_secs());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Saves `text` to `path` as editors do: a temporary file renamed over it.
fn save(path: &Path, text: &[u8]) {
    let temp = path.with_extension("saving");
    std::fs::write(&temp, text).expect("write the temporary");
    std::fs::rename(&temp, path).expect("rename over the file");
}

/// A scene dir with `look.sl` and `scene.toml` (32x32, `spp` samples, path tracer).
fn scene_dir(name: &str, spp: u32) -> PathBuf {
    scene_dir_sized(name, 32, spp)
}

/// [`scene_dir`] with a `size` x `size` image.
fn scene_dir_sized(name: &str, size: u32, spp: u32) -> PathBuf {
    scene_dir_rendered(name, &format!("width = {size}\nheight = {size}\nspp = {spp}\nseed = 1\nintegrator = \"path\"\n"))
}

/// The test scene with `render` as its `[render]` table (and whatever tables follow it).
fn scene_dir_rendered(name: &str, render: &str) -> PathBuf {
    let dir = common::render_temp_dir(name);
    std::fs::write(dir.join("look.sl"), SHADER).expect("shader");
    let scene = format!("[render]\n{render}\n[camera]\nposition = [0, 1, 4]\nlook_at = [0, 0.5, 0]\nup = [0, 1, 0]\nfov = 45\n{}", common::sphere_floor_and_light(Path::new("look.sl")));
    std::fs::write(dir.join("scene.toml"), scene).expect("scene");
    dir
}

/// The lines a child writes on `pipe`, as they come, read on a thread of their own.
fn lines_of(pipe: impl std::io::Read + Send + 'static) -> mpsc::Receiver<String> {
    let (send, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if send.send(line).is_err() {
                break;
            }
        }
    });
    lines
}

/// A running `shadecut look`, killed when dropped.
struct Look {
    child: Child,
    /// `127.0.0.1:PORT`, or empty with --no-web.
    addr: String,
    stdout: mpsc::Receiver<String>,
}

impl Drop for Look {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Look {
    /// Starts `look` in `dir` with `args` after the scene and waits for its first line.
    fn start(dir: &Path, args: &[&str]) -> Look {
        Look::start_with(dir, args, &[])
    }

    /// [`Look::start`] with environment variables (the server's limits).
    fn start_with(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Look {
        let mut child = Command::new(env!("CARGO_BIN_EXE_shadecut"))
            .args(["look", "scene.toml", "--threads", "1"])
            .args(args)
            .envs(env.iter().copied())
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("shadecut runs");
        let stdout = lines_of(child.stdout.take().expect("piped"));
        let first = match stdout.recv_timeout(DEADLINE) {
            Ok(l) => l,
            Err(_) => {
                let _ = child.kill();
                let mut err = String::new();
                let _ = child.stderr.take().expect("piped").read_to_string(&mut err);
                panic!("look printed nothing within the deadline; stderr:\n{err}");
            }
        };
        let addr = first.split("http://").nth(1).map(|r| r.split('/').next().unwrap_or_default().to_string()).unwrap_or_default();
        Look { child, addr, stdout }
    }

    fn status(&self) -> Value {
        let (code, body) = http(&self.addr, "GET", "/status", None);
        assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
        serde_json::from_slice(&body).expect("status is JSON")
    }

    /// The image once the progression is complete, with the status it was taken under.
    fn finished_image(&self, what: &str) -> (Vec<u8>, Value) {
        poll(what, || {
            let s = self.status();
            let done = s["pass"].as_u64() > Some(0) && s["spp"] == s["target_spp"];
            let (code, png) = http(&self.addr, "GET", "/image.png", None);
            // Still complete after the fetch: the image belongs to this status.
            (done && code == 200 && self.status()["version"] == s["version"]).then_some((png, s))
        })
    }

    /// stdout lines printed so far.
    fn lines(&self) -> Vec<String> {
        self.stdout.try_iter().collect()
    }
}

/// One HTTP/1.0 request to `addr` with its own Host header; the status code and body.
fn http(addr: &str, method: &str, path: &str, body: Option<&str>) -> (u16, Vec<u8>) {
    raw_http(addr, &format!("{method} {path} HTTP/1.0\r\nHost: {addr}\r\nContent-Length: {}\r\n\r\n{}", body.map_or(0, str::len), body.unwrap_or("")))
}

fn raw_http(addr: &str, request: &str) -> (u16, Vec<u8>) {
    let mut stream = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect to {addr}: {e}"));
    stream.set_read_timeout(Some(DEADLINE)).expect("timeout");
    stream.write_all(request.as_bytes()).expect("send");
    let mut response = Vec::new();
    stream.read_to_end(&mut response).expect("read the response");
    let split = response.windows(4).position(|w| w == b"\r\n\r\n").expect("a header");
    let head = String::from_utf8_lossy(&response[..split]).into_owned();
    let code = head.split_whitespace().nth(1).and_then(|c| c.parse().ok()).expect("a status code");
    (code, response[split + 4..].to_vec())
}

#[test]
fn a_shader_save_changes_the_image_a_broken_one_keeps_it_and_a_parameter_compiles_nothing() {
    let dir = scene_dir("look-api", 4);
    let look = Look::start(&dir, &["--port", "0", "-o", "saved.exr"]);
    assert!(!look.addr.is_empty(), "no URL printed");
    let (first, status) = look.finished_image("the first image");
    assert_eq!(status["compiles"], 1, "{status}");
    let white = |s: &Value| s["materials"][0]["params"].clone();
    assert_eq!(white(&status)[0]["name"], "Kd");
    assert_eq!(white(&status)[1]["kind"], "float");

    save(&dir.join("look.sl"), SHADER_DARKER.as_bytes());
    let (darker, status) = poll("a changed image after the shader save", || {
        let (png, s) = look.finished_image("the darker image");
        (png != first).then_some((png, s))
    });
    assert_eq!(status["compiles"], 2, "{status}");
    assert!(status["last_change"].as_str().is_some_and(|c| c.contains("look.sl")), "{status}");

    save(&dir.join("look.sl"), SHADER_BROKEN.as_bytes());
    let problems = poll("the broken shader's error", || {
        let s = look.status();
        s["problems"].as_array().filter(|p| !p.is_empty()).cloned()
    });
    let p = &problems[0];
    assert!(p["file"].as_str().is_some_and(|f| f.ends_with("look.sl")), "{p}");
    assert_eq!((p["line"].as_u64(), p["column"].as_u64()), (Some(3), Some(17)), "{p}");
    assert!(p["text"].as_str().is_some_and(|t| t.contains("return Kd * * gain;")), "the caret picture: {p}");
    let (kept, _) = look.finished_image("the image under the broken shader");
    assert_eq!(kept, darker, "a broken shader keeps the last image");

    save(&dir.join("look.sl"), SHADER.as_bytes());
    let status = poll("the error to go", || Some(look.status()).filter(|s| s["problems"].as_array().is_some_and(|p| p.is_empty())));
    let compiles = status["compiles"].as_u64().expect("a count");
    assert_eq!(compiles, 4, "two saves since: {status}");
    let (fixed, _) = look.finished_image("the fixed image");

    let (code, body) = http(&look.addr, "POST", "/param", Some(r#"{"material":"m","param":"gain","value":3.5}"#));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let (brighter, status) = poll("the image after the parameter edit", || {
        let (png, s) = look.finished_image("the brighter image");
        (png != fixed).then_some((png, s))
    });
    assert_eq!(status["compiles"].as_u64(), Some(compiles), "a parameter edit compiles nothing: {status}");
    assert_eq!(status["materials"][0]["params"][1]["value"][0], 3.5, "{status}");
    assert_ne!(brighter, first);

    let (code, body) = http(&look.addr, "POST", "/save", None);
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let exr = shadecut::render::film::exr::read(&dir.join("saved.exr")).expect("the saved EXR reads");
    assert_eq!((exr.width, exr.height), (32, 32));
    let lines = look.lines().join("\n");
    assert!(lines.contains("reload: shader look.sl (compiled 1,") && lines.contains("first pass"), "{lines}");
    assert!(lines.contains("param: m.gain (compiled 0;"), "{lines}");
}

/// The session under the loop, driven directly: a batch of file events compiles a shader only
/// if its text differs from what was last compiled here (a save whose events arrive in two
/// batches, or a rescan, compiles once), and an unchanged broken shader stays broken.
#[test]
fn events_that_leave_a_shader_as_it_was_compile_nothing() {
    use shadecut::look::Session;
    let dir = scene_dir("look-session", 1);
    let shader = dir.join("look.sl");
    let mut session = Session::open(&dir.join("scene.toml"), Default::default()).expect("the scene loads");
    assert_eq!(session.compiles, 1);
    save(&shader, SHADER_DARKER.as_bytes());
    let first = session.reload(Some(std::slice::from_ref(&shader)));
    assert_eq!((first.compiled, first.restarted), (1, true), "{:?}", first.what);
    let again = session.reload(Some(std::slice::from_ref(&shader)));
    assert_eq!((again.compiled, again.restarted, again.what.len()), (0, false, 0), "{:?}", again.what);
    let rescan = session.reload(None);
    assert_eq!(rescan.compiled, 0, "a rescan with no shader changed: {:?}", rescan.what);

    save(&shader, SHADER_BROKEN.as_bytes());
    assert_eq!(session.reload(Some(std::slice::from_ref(&shader))).compiled, 1);
    assert_eq!(session.problems().len(), 1);
    assert_eq!(session.reload(Some(std::slice::from_ref(&shader))).compiled, 0);
    assert_eq!(session.problems().len(), 1, "still broken");
    save(&shader, SHADER.as_bytes());
    let fixed = session.reload(Some(std::slice::from_ref(&shader)));
    assert_eq!((fixed.compiled, fixed.restarted), (1, true));
    assert!(session.problems().is_empty());
    assert_eq!(session.compiles, 4);
}

#[test]
fn requests_outside_the_routes_or_with_bad_values_are_refused() {
    let dir = scene_dir("look-refuse", 1);
    let look = Look::start(&dir, &["--port", "0"]);
    look.finished_image("the first image");
    for path in ["/../scene.toml", "/..%2fscene.toml", "/%2e%2e/scene.toml", "/image.png/../../scene.toml"] {
        let (code, body) = http(&look.addr, "GET", path, None);
        assert_eq!(code, 400, "{path}: {}", String::from_utf8_lossy(&body));
    }
    for path in ["/scene.toml", "/look.sl", "/etc/passwd"] {
        assert_eq!(http(&look.addr, "GET", path, None).0, 404, "{path}");
    }
    let (code, _) = raw_http(&look.addr, "GET /status HTTP/1.0\r\nHost: attacker.example:80\r\n\r\n");
    assert_eq!(code, 403, "another host name (DNS rebinding)");
    let body = r#"{"material":"m","param":"gain","value":2}"#;
    let (code, _) = raw_http(&look.addr, &format!("POST /param HTTP/1.0\r\nHost: {}\r\nOrigin: http://attacker.example\r\nContent-Length: {}\r\n\r\n{body}", look.addr, body.len()));
    assert_eq!(code, 403, "a post from another site's page");
    for (body, want) in [
        (r#"{"material":"m","param":"gain","value":1e39}"#, "finite"),
        (r#"{"material":"m","param":"gain","value":"NaN"}"#, "finite"),
        (r#"{"material":"m","param":"nope","value":1}"#, "no parameter `nope`"),
        (r#"{"material":"x","param":"gain","value":1}"#, "no material `x`"),
        (r#"{"material":"m","param":"gain","value":[1,2,3]}"#, "one number"),
        (r#"{"material":"m","param":"gain","value":1,"path":"/tmp/x"}"#, "unknown field"),
    ] {
        let (code, reply) = http(&look.addr, "POST", "/param", Some(body));
        let reply = String::from_utf8_lossy(&reply);
        assert!(code == 400 && reply.contains(want), "{body}: {code} {reply}");
    }
    assert_eq!(look.status()["compiles"], 1);
}

#[test]
fn more_than_2_to_the_24_samples_per_pixel_are_refused_before_looking() {
    // Eye samples are numbered `(pixel << 24) | sample`: `look --spp 16777217` (or a scene's
    // render.spp above 2^24) ran until its last passes drew the next pixels' rays. The flag is
    // refused at once (no edit fixes it); the scene's value is shown and waited on, like any
    // scene that does not load.
    let start_look = |spp_in_scene: u32, args: &[&str]| {
        let dir = scene_dir(&format!("look-spp-{spp_in_scene}"), spp_in_scene);
        Command::new(env!("CARGO_BIN_EXE_shadecut"))
            .current_dir(&dir)
            .args(["look", "scene.toml", "--no-web", "--threads", "1"])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("runs")
    };
    let out = common::wait_within(start_look(1, &["--spp", "16777217"]), DEADLINE.as_secs(), "look --spp 16777217 (not refused)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("--spp 16777217: more than 2^24 = 16777216 eye rays per pixel"), "{err}");

    let mut child = start_look(16777217, &[]);
    let lines = lines_of(child.stderr.take().expect("piped"));
    let shown = poll("the scene's spp error", || lines.try_recv().ok().filter(|l| l.contains("render.spp = 16777217: more than 2^24 = 16777216 eye rays per pixel")));
    std::thread::sleep(Duration::from_millis(300));
    let waiting = child.try_wait().expect("waits").is_none();
    let _ = child.kill();
    let _ = child.wait();
    assert!(waiting, "look exited instead of waiting for a fix: {shown}");
}

#[test]
fn a_bind_beyond_localhost_is_refused_unless_asked() {
    let dir = scene_dir("look-bind", 1);
    let (code, _, err) = common::run_shadecut_in(&dir, &["look", "scene.toml", "--bind", "0.0.0.0", "--port", "0", "--threads", "1"]);
    assert!(code == 1 && err.contains("--allow-remote"), "{code}: {err}");
}

/// How long a refusal may take to arrive: it is immediate, but the machine may be loaded.
const REPLY_WITHIN: Duration = Duration::from_secs(10);

fn connect(addr: &str) -> TcpStream {
    let stream = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect to {addr}: {e}"));
    stream.set_read_timeout(Some(REPLY_WITHIN)).expect("timeout");
    stream
}

/// Reads the reply on `stream` to its end: the status code and the whole text, or `None` when
/// the connection ended or timed out without one.
fn reply_of(mut stream: TcpStream) -> Option<(u16, String)> {
    let mut response = Vec::new();
    // What arrived before an error (a reset after the reply, a timeout) is kept.
    let _ = stream.read_to_end(&mut response);
    let text = String::from_utf8_lossy(&response).into_owned();
    let code = text.strip_prefix("HTTP/1.")?.split_whitespace().nth(1)?.parse().ok()?;
    Some((code, text))
}

/// Sends `request` (sending errors ignored: the server may refuse before the end) and reads
/// the reply.
fn exchange(addr: &str, request: &[u8]) -> Option<(u16, String)> {
    let mut stream = connect(addr);
    let _ = stream.write_all(request);
    reply_of(stream)
}

/// Opens `GET /events` and reads the reply's head: the stream (still open) when it is a 200,
/// else the refusal.
fn open_events(addr: &str) -> Result<TcpStream, Option<(u16, String)>> {
    let mut stream = connect(addr);
    stream.write_all(format!("GET /events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()).expect("send");
    let mut head = Vec::new();
    let mut byte = [0u8];
    while !head.ends_with(b"\r\n\r\n") {
        match stream.read(&mut byte) {
            Ok(1) => head.push(byte[0]),
            _ => break,
        }
    }
    if head.starts_with(b"HTTP/1.1 200 ") {
        return Ok(stream);
    }
    let mut rest = Vec::new();
    let _ = stream.read_to_end(&mut rest);
    head.extend(rest);
    let text = String::from_utf8_lossy(&head).into_owned();
    Err(text.split_whitespace().nth(1).and_then(|c| c.parse().ok()).map(|c| (c, text)))
}

#[test]
fn a_request_head_or_body_over_its_cap_is_refused_without_reading_on() {
    let dir = scene_dir("look-caps", 1);
    let look = Look::start(&dir, &["--port", "0"]);
    let addr = &look.addr;
    // A header line that never ends (80 KiB so far, and still open): answered past the cap.
    let mut long = format!("GET /status HTTP/1.1\r\nHost: {addr}\r\nX-Long: ").into_bytes();
    long.extend(std::iter::repeat_n(b'a', 80 << 10));
    let reply = exchange(addr, &long);
    assert_eq!(reply.as_ref().map(|r| r.0), Some(431), "{reply:?}");
    // The same for a request line.
    let mut line = b"GET /".to_vec();
    line.extend(std::iter::repeat_n(b'a', 80 << 10));
    let reply = exchange(addr, &line);
    assert_eq!(reply.as_ref().map(|r| r.0), Some(431), "{reply:?}");
    // A body announced beyond the cap is refused before any of it is read.
    let reply = exchange(addr, format!("POST /param HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 100000000\r\n\r\n").as_bytes());
    assert_eq!(reply.as_ref().map(|r| r.0), Some(413), "{reply:?}");
    assert_eq!(look.status()["compiles"], 1, "the server still answers");
}

#[test]
fn a_foreign_origin_is_refused_with_allow_remote_too_and_a_duplicated_host_is_400() {
    let dir = scene_dir("look-origin", 1);
    let look = Look::start(&dir, &["--port", "0", "--bind", "127.0.0.1", "--allow-remote"]);
    let addr = &look.addr;
    let port = addr.rsplit(':').next().expect("a port");
    let body = r#"{"material":"m","param":"gain","value":2}"#;
    let post = |host: &str, origin: &str| exchange(addr, format!("POST /param HTTP/1.1\r\nHost: {host}\r\nOrigin: {origin}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\r\n{body}", body.len()).as_bytes()).map(|r| r.0);
    assert_eq!(post(addr, "http://attacker.example"), Some(403), "another site's page, served beyond localhost");
    assert_eq!(post(&format!("studio.example:{port}"), "http://attacker.example"), Some(403));
    assert_eq!(post(&format!("studio.example:{port}"), &format!("http://studio.example:{port}")), Some(200), "the page under the name it was reached by");
    assert_eq!(look.status()["materials"][0]["params"][1]["value"][0], 2.0);
    // Another site's page holding an event stream open (browsers send an Origin with it).
    let reply = exchange(addr, format!("GET /events HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://attacker.example\r\n\r\n").as_bytes());
    assert_eq!(reply.as_ref().map(|r| r.0), Some(403), "{reply:?}");
    for heads in [format!("Host: {addr}\r\nHost: {addr}"), format!("Host: {addr}\r\nHost: attacker.example")] {
        let reply = exchange(addr, format!("GET /status HTTP/1.1\r\n{heads}\r\n\r\n").as_bytes());
        assert_eq!(reply.as_ref().map(|r| r.0), Some(400), "{heads}: {reply:?}");
    }
}

#[test]
fn connections_and_event_streams_are_capped_and_a_closed_one_frees_its_place() {
    let dir = scene_dir("look-connections", 1);
    // Four connections, so at most two event streams; clients get a minute for a request, so
    // that none of the idle ones below times out during the test.
    let look = Look::start_with(&dir, &["--port", "0"], &[("SHADECUT_LOOK_MAX_CONNECTIONS", "4"), ("SHADECUT_LOOK_CLIENT_TIMEOUT_MS", "60000")]);
    let addr = &look.addr;
    // Connections are accepted in order, so once `first` has its reply the idle ones are in.
    let idle = [connect(addr), connect(addr)];
    let first = open_events(addr).expect("an event stream");
    let _second = open_events(addr).expect("a second event stream");
    let reply = reply_of(connect(addr));
    assert!(reply.as_ref().is_some_and(|(code, text)| *code == 503 && text.contains("connections")), "a fifth connection: {reply:?}");
    // Once an idle connection is closed (the server sees it at its own pace), a third event
    // stream is a connection allowed but one stream too many.
    drop(idle);
    let refused = poll("a third event stream refused as such", || match open_events(addr) {
        Ok(_) => panic!("a third event stream was served"),
        // Still one connection too many (a refusal at the door may reach us as a reset).
        Err(None) => None,
        Err(Some((503, text))) if text.contains("connections") => None,
        Err(other) => Some(other),
    });
    assert!(refused.as_ref().is_some_and(|(code, text)| *code == 503 && text.contains("event streams")), "{refused:?}");
    // A page that goes away frees its stream for the next, soon (the server looks every
    // second), not at its next write (a keep-alive comment comes every 15 s).
    drop(first);
    poll_within(REPLY_WITHIN, "an event stream once one closed", || open_events(addr).ok());
}

#[test]
fn a_client_that_sends_its_request_slowly_is_timed_out() {
    let dir = scene_dir("look-slow", 1);
    let look = Look::start_with(&dir, &["--port", "0"], &[("SHADECUT_LOOK_CLIENT_TIMEOUT_MS", "300")]);
    let mut stream = connect(&look.addr);
    stream.write_all(b"GET /status HTTP/1.1\r\n").expect("send");
    stream.set_read_timeout(Some(Duration::from_millis(50))).expect("timeout");
    // One header line every 50 ms, each within any read timeout: only a deadline on the whole
    // request ends it.
    let start = Instant::now();
    let mut reply = [0u8; 256];
    let got = loop {
        assert!(start.elapsed() < REPLY_WITHIN, "a request sent slowly was held for {} s", REPLY_WITHIN.as_secs());
        let _ = stream.write_all(b"X-Slow: 1\r\n");
        match stream.read(&mut reply) {
            Ok(0) => panic!("closed without a reply"),
            Ok(n) => break n,
            Err(_) => continue,
        }
    };
    let mut all = reply[..got].to_vec();
    stream.set_read_timeout(Some(REPLY_WITHIN)).expect("timeout");
    let _ = stream.read_to_end(&mut all);
    let text = String::from_utf8_lossy(&all);
    assert!(text.starts_with("HTTP/1.1 408 "), "{text}");
}

#[test]
fn a_non_ascii_path_or_a_body_shorter_than_its_length_is_answered_400() {
    let dir = scene_dir("look-malformed", 1);
    let look = Look::start(&dir, &["--port", "0"]);
    let addr = &look.addr;
    let reply = exchange(addr, format!("GET /caf\u{e9} HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes());
    assert_eq!(reply.as_ref().map(|r| r.0), Some(400), "{reply:?}");
    let mut stream = connect(addr);
    stream.write_all(format!("POST /param HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 100\r\n\r\n{{\"material\"").as_bytes()).expect("send");
    stream.shutdown(std::net::Shutdown::Write).expect("half-close");
    let reply = reply_of(stream);
    assert!(reply.as_ref().is_some_and(|(code, text)| *code == 400 && text.contains("100")), "{reply:?}");
}

#[test]
fn a_parameter_edit_whose_reply_timed_out_is_not_applied() {
    // Passes whose start cannot be interrupted for long against the loop's 10 ms (lightcuts
    // builds 200,000 VPLs and their light tree before its first tile; a change interrupts a
    // pass only between tiles): most edits arrive during one and time out.
    let dir = scene_dir_rendered("look-late", "width = 32\nheight = 32\nspp = 1024\nseed = 1\nintegrator = \"lightcuts\"\n\n[vpl]\ndirect = 200000\nindirect = 0\n");
    let look = Look::start_with(&dir, &["--port", "0"], &[("SHADECUT_LOOK_LOOP_TIMEOUT_MS", "10")]);
    let gain = || look.status()["materials"][0]["params"][1]["value"][0].as_f64();
    let mut late = None;
    for value in 2..40 {
        let body = format!(r#"{{"material":"m","param":"gain","value":{value}}}"#);
        let (code, reply) = http(&look.addr, "POST", "/param", Some(&body));
        let reply = String::from_utf8_lossy(&reply).into_owned();
        match code {
            // Taken between passes: applied before the answer.
            200 => assert_eq!(gain(), Some(value as f64)),
            503 => {
                assert!(reply.contains("not applied"), "{reply}");
                late = Some(value as f64);
                break;
            }
            _ => panic!("{code} {reply}"),
        }
    }
    let late = late.expect("no edit timed out: every pass was shorter than 10 ms");
    // The loop has read its requests twice since then: the withdrawn edit was dropped.
    let pass = look.status()["pass"].as_u64().expect("a pass");
    poll("two more passes", || (look.status()["pass"].as_u64() >= Some(pass + 2)).then_some(()));
    assert_ne!(gain(), Some(late), "a timed-out edit was applied later");
}

/// Sets the test shader's `gain` from the page; panics unless it is applied.
fn set_gain(look: &Look, gain: f32) {
    let body = format!(r#"{{"material":"m","param":"gain","value":{gain}}}"#);
    let (code, reply) = http(&look.addr, "POST", "/param", Some(&body));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&reply));
}

/// A finished image of `session` (its whole progression, in this process).
fn finished(session: &mut shadecut::look::Session) -> Vec<glam::Vec3> {
    while let Some(pass) = session.render_pass() {
        pass.expect("the pass renders");
    }
    session.progression.image()
}

#[test]
fn a_light_edit_keeps_the_geometry_and_renders_as_a_fresh_load() {
    let dir = scene_dir_sized("look-light-edit", 24, 2);
    let scene = dir.join("scene.toml");
    let mut session = shadecut::look::Session::open(&scene, Default::default()).expect("the scene loads");
    let geometry = session.scene.accel.clone();
    let text = std::fs::read_to_string(&scene).expect("scene");
    // The sun moves: the lights and their VPLs change, the shapes do not.
    let moved = text.replace("direction = [0.3, 0.8, 0.5]", "direction = [-0.6, 0.7, 0.2]");
    assert_ne!(moved, text);
    std::fs::write(&scene, &moved).expect("scene");
    let reload = session.reload(Some(std::slice::from_ref(&scene)));
    assert!(reload.restarted, "the edit was taken");
    assert!(Arc::ptr_eq(&geometry, &session.scene.accel), "a light edit rebuilt the geometry");
    let mut fresh = shadecut::look::Session::open(&scene, Default::default()).expect("the scene loads");
    assert!(!Arc::ptr_eq(&geometry, &fresh.scene.accel));
    assert!(finished(&mut session) == finished(&mut fresh), "the kept geometry renders otherwise than a fresh load");

    // A shape edit, and a reload of everything (the watcher lost events), build it again.
    std::fs::write(&scene, moved.replace("radius = 0.5", "radius = 0.4")).expect("scene");
    session.reload(Some(std::slice::from_ref(&scene)));
    assert!(!Arc::ptr_eq(&geometry, &session.scene.accel), "a shape edit kept the old geometry");
    let shaped = session.scene.accel.clone();
    session.reload(None);
    assert!(!Arc::ptr_eq(&shaped, &session.scene.accel), "a reload of everything kept the geometry");
}

#[test]
fn a_change_interrupts_the_pass_under_way() {
    // A first pass of about a second (1024x1024 at one sample on one thread), edited twice:
    // the second edit arrives 100 ms into the pass the first one started.
    let dir = scene_dir_sized("look-interrupt", 1024, 4);
    let look = Look::start(&dir, &["--port", "0"]);
    set_gain(&look, 2.0);
    std::thread::sleep(Duration::from_millis(100));
    set_gain(&look, 3.0);
    let status = look.status();
    assert!(status["interrupted"].as_u64() >= Some(1), "no pass was interrupted: {status}");
    assert_eq!(status["materials"][0]["params"][1]["value"][0].as_f64(), Some(3.0));
    assert_eq!(status["spp"], 0, "the edit was taken before any pass of its progression");
}

#[test]
fn a_change_shows_a_draft_first_and_the_finished_image_is_the_same_without_it() {
    // 512x512 on one thread: a pass is slow enough (well over the draft's 8 ms) that a change
    // starts with a draft.
    let dir = scene_dir_sized("look-draft", 512, 4);
    let look = Look::start(&dir, &["--port", "0"]);
    let (first, status) = look.finished_image("the first image");
    assert_eq!(status["drafts"], 0, "the first progression has no draft: {status}");
    set_gain(&look, 2.0);
    let (brighter, _) = poll("the brighter image", || {
        let (png, s) = look.finished_image("the brighter image");
        (png != first).then_some((png, s))
    });
    set_gain(&look, 1.0);
    let (again, status) = poll("the image at the default gain", || {
        let (png, s) = look.finished_image("the image at the default gain");
        (png != brighter).then_some((png, s))
    });
    assert!(status["drafts"].as_u64() >= Some(2), "each edit's progression starts with a draft: {status}");
    assert!(again == first, "the finished image after a draft differs from the one without");
}

#[test]
fn the_camera_moves_and_the_integrator_changes_from_the_page_without_a_compile() {
    let dir = scene_dir("look-view", 1);
    let look = Look::start(&dir, &["--port", "0"]);
    let (first, status) = look.finished_image("the first image");
    let compiles = status["compiles"].clone();
    let camera = status["camera"].clone();
    assert_eq!(camera["from_page"], false, "{camera}");
    assert_eq!(camera["position"], serde_json::json!([0.0, 1.0, 4.0]), "the scene's camera: {camera}");

    let (code, body) = http(&look.addr, "POST", "/view", Some(r#"{"position":[1.5,1.2,3.5],"look_at":[0,0.5,0],"up":[0,1,0]}"#));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let (moved, status) = poll("the moved camera's image", || {
        let (png, s) = look.finished_image("the moved image");
        (png != first).then_some((png, s))
    });
    assert_eq!(status["camera"]["position"], serde_json::json!([1.5, 1.2, 3.5]), "{}", status["camera"]);
    assert_eq!(status["camera"]["from_page"], true);
    assert_eq!(status["compiles"], compiles, "a camera move compiles nothing");

    for (body, why) in [
        (r#"{"position":[0,0.5,0],"look_at":[0,0.5,0],"up":[0,1,0]}"#, "apart from its position"),
        (r#"{"position":[0,2,0],"look_at":[0,0,0],"up":[0,1,0]}"#, "not along the view"),
        (r#"{"position":[1,2],"look_at":[0,0,0],"up":[0,1,0]}"#, "three numbers"),
        (r#"{"position":[1,2,1e39],"look_at":[0,0,0],"up":[0,1,0]}"#, "finite"),
        (r#"{"position":[1,2,3],"look_at":[0,0,0],"up":[0,1,0],"fov":10}"#, "unknown field `fov`"),
        (r#"{"integrator":"path"}"#, "unknown field `integrator`"),
    ] {
        let (code, reply) = http(&look.addr, "POST", "/view", Some(body));
        let reply = String::from_utf8_lossy(&reply);
        assert!(code == 400 && reply.contains(why), "{body}: {code} {reply}");
    }
    assert_eq!(look.status()["camera"]["position"], serde_json::json!([1.5, 1.2, 3.5]), "a refused view changes nothing");

    // An AOV instead of the image, then the image again: the same samples, the same image.
    // The switch restarts the progression (the status says no pass until the next), so the
    // next finished image is the AOV's.
    let show = |aov: &str| {
        let (code, body) = http(&look.addr, "POST", "/aov", Some(&format!(r#"{{"aov":"{aov}"}}"#)));
        assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
        let (png, s) = look.finished_image("the image after a switch");
        assert_eq!(s["shown"], aov, "{s}");
        (png, s)
    };
    let mut seen = vec![moved.clone()];
    for aov in ["normal", "depth", "albedo"] {
        let (png, status) = show(aov);
        assert!(!seen.contains(&png) && status["compiles"] == compiles, "{aov}: an image seen before, or a compile: {status}");
        seen.push(png);
    }
    let (code, body) = http(&look.addr, "POST", "/aov", Some(r#"{"aov":"glow"}"#));
    assert!(code == 400 && String::from_utf8_lossy(&body).contains("unknown AOV `glow`"), "{code}");
    let (again, _) = show("image");
    assert_eq!(again, moved, "back to the image: the same samples give the same image");

    // The preview's exposure re-encodes the image: no pass, no compile.
    let passes = look.status()["pass"].clone();
    let (code, body) = http(&look.addr, "POST", "/exposure", Some(r#"{"stops":1.5}"#));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let status = poll("the exposed preview", || Some(look.status()).filter(|s| s["exposure"] == 1.5));
    assert_eq!((status["pass"].clone(), status["compiles"].clone()), (passes, compiles.clone()), "an exposure change renders nothing");
    let (_, brighter) = http(&look.addr, "GET", "/image.png", None);
    assert_ne!(brighter, moved, "the exposed preview differs");
    for body in [r#"{"stops":40}"#, r#"{"stops":"up"}"#, r#"{"ev":1}"#] {
        let (code, _) = http(&look.addr, "POST", "/exposure", Some(body));
        assert_eq!(code, 400, "{body}");
    }

    let (code, body) = http(&look.addr, "POST", "/integrator", Some(r#"{"integrator":"brute"}"#));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let status = poll("the brute-force image", || {
        let (png, s) = look.finished_image("the brute image");
        (s["integrator"] == "brute" && png != moved).then_some(s)
    });
    assert_eq!(status["camera"]["position"], serde_json::json!([1.5, 1.2, 3.5]), "the page's view stays across the rebuild");
    assert_eq!(status["compiles"], compiles, "another integrator compiles no shader");
    let (code, body) = http(&look.addr, "POST", "/integrator", Some(r#"{"integrator":"raytrace"}"#));
    assert!(code == 400 && String::from_utf8_lossy(&body).contains("unknown integrator `raytrace`"), "{code}");

    let (code, body) = http(&look.addr, "POST", "/view", Some(r#"{"reset":true}"#));
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let status = poll("the scene file's camera again", || Some(look.status()).filter(|s| s["camera"]["from_page"] == false));
    assert_eq!(status["camera"]["position"], serde_json::json!([0.0, 1.0, 4.0]));
}

#[test]
fn a_scene_that_fails_at_start_is_shown_and_waited_for_until_it_loads() {
    let dir = scene_dir("look-failing-start", 1);
    let scene = std::fs::read_to_string(dir.join("scene.toml")).expect("scene");
    std::fs::write(dir.join("scene.toml"), scene.replace("fov = 45", "fov = [")).expect("broken scene");
    let look = Look::start(&dir, &["--port", "0"]);
    assert!(!look.addr.is_empty(), "no URL printed: the page serves while the scene does not load");
    let p = poll("the scene's error on the page", || look.status()["problems"].as_array().and_then(|p| p.first().cloned()));
    assert!(p["file"].as_str().is_some_and(|f| f.ends_with("scene.toml")) && p["line"].as_u64().is_some(), "{p}");
    assert_eq!(look.status()["pass"], 0, "no image without a scene");
    let (code, body) = http(&look.addr, "POST", "/param", Some(r#"{"material":"m","param":"gain","value":2}"#));
    assert_ne!(code, 200, "a parameter edit before the scene loads: {}", String::from_utf8_lossy(&body));
    assert!(String::from_utf8_lossy(&body).contains("not loaded"), "{}", String::from_utf8_lossy(&body));
    // The page, in a browser when there is one: the error while it waits, the image once fixed.
    let mut browser = chromium_available().then(|| Browser::open(&format!("http://{}/", look.addr), &dir.join("profile")));
    if let Some(b) = browser.as_mut() {
        poll("the scene's error in the page", || b.eval("(document.getElementById('problems') || { textContent: null }).textContent").as_str().filter(|t| t.contains("scene.toml")).map(str::to_string));
        assert!(b.eval(IMAGE_IN_PAGE).is_null(), "no image before the scene loads");
    }
    save(&dir.join("scene.toml"), scene.as_bytes());
    let (_, status) = look.finished_image("the image once the scene is fixed");
    assert!(status["problems"].as_array().is_some_and(|p| p.is_empty()), "{status}");
    if let Some(b) = browser.as_mut() {
        poll("the image in the page once the scene is fixed", || {
            let empty = b.eval("(document.getElementById('problems') || { textContent: null }).textContent").as_str() == Some("");
            (empty && !b.eval(IMAGE_IN_PAGE).is_null()).then_some(())
        });
    }
    let lines = look.lines().join("\n");
    assert!(lines.contains("does not load; waiting for a fix") && lines.contains("scene.toml loaded"), "{lines}");
}

#[test]
fn a_broken_scene_keeps_the_previous_one_and_a_half_written_texture_is_retried() {
    let dir = scene_dir("look-scene", 1);
    let texture = "color look(float gain = 1)\n{\n    return texture(\"t.png\", S, T) * gain * max(dot(N, L), 0);\n}\n";
    shadecut::render::film::png::write_rgb(&dir.join("t.png"), 2, 2, &[glam::Vec3::splat(0.5); 4]).expect("texture");
    std::fs::write(dir.join("look.sl"), texture).expect("shader");
    let look = Look::start(&dir, &["--port", "0"]);
    let (first, _) = look.finished_image("the first image");

    let scene = std::fs::read_to_string(dir.join("scene.toml")).expect("scene");
    save(&dir.join("scene.toml"), scene.replace("fov = 45", "fov = [").as_bytes());
    let p = poll("the scene's error", || look.status()["problems"].as_array().and_then(|p| p.first().cloned()));
    assert!(p["file"].as_str().is_some_and(|f| f.ends_with("scene.toml")) && p["line"].as_u64().is_some(), "{p}");
    assert_eq!(look.finished_image("the kept scene").0, first);
    save(&dir.join("scene.toml"), scene.replace("fov = 45", "fov = 30").as_bytes());
    let (narrower, _) = poll("the scene's new camera", || {
        let (png, s) = look.finished_image("the narrower image");
        (png != first && s["problems"].as_array().is_some_and(|p| p.is_empty())).then_some((png, s))
    });

    let png = std::fs::read(dir.join("t.png")).expect("texture");
    save(&dir.join("t.png"), &png[..png.len() / 2]);
    let p = poll("the texture's error", || look.status()["problems"].as_array().and_then(|p| p.first().cloned()));
    assert!(p["text"].as_str().is_some_and(|t| t.contains("t.png")), "{p}");
    assert_eq!(look.finished_image("the kept texture").0, narrower);
    shadecut::render::film::png::write_rgb(&dir.join("t.png"), 2, 2, &[glam::Vec3::splat(0.9); 4]).expect("texture");
    poll("the texture retried", || {
        let (png, s) = look.finished_image("the brighter texture");
        (png != narrower && s["problems"].as_array().is_some_and(|p| p.is_empty())).then_some(())
    });
}

#[test]
fn no_web_writes_the_preview_after_each_pass_and_ctrl_c_leaves_no_partial_file() {
    let dir = scene_dir("look-noweb", 2);
    let mut look = Look::start(&dir, &["--no-web"]);
    let png = dir.join("scene.png");
    let first = poll("the first preview", || std::fs::read(&png).ok());
    save(&dir.join("look.sl"), SHADER_DARKER.as_bytes());
    poll("a changed preview", || std::fs::read(&png).ok().filter(|p| *p != first));
    // SAFETY: a signal to our own child process.
    assert_eq!(unsafe { libc::kill(look.child.id() as i32, libc::SIGINT) }, 0);
    let status = poll("the exit after Ctrl-C", || look.child.try_wait().expect("waitable"));
    assert!(status.success(), "{status}");
    let left: Vec<String> = std::fs::read_dir(&dir).expect("dir").filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".partial")).collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(look.lines().iter().any(|l| l == "look: stopped"));
}

/// `--no-web` prints a line per pass and writes the EXR (-o) once the image reaches its
/// samples, with nothing on the page's side to ask for it; `--open` there is warned of.
#[test]
fn no_web_prints_each_pass_and_writes_the_exr_when_the_image_is_complete() {
    let dir = scene_dir("look-noweb-exr", 4);
    let mut look = Look::start(&dir, &["--no-web", "--open", "-o", "kept.exr"]);
    let exr = dir.join("kept.exr");
    let image = poll("the EXR of the complete image", || shadecut::render::film::exr::read(&exr).ok());
    assert_eq!((image.width, image.height), (32, 32));
    let mut lines = Vec::new();
    poll("the pass lines and the wrote line", || {
        lines.extend(look.lines());
        (lines.iter().any(|l| l.starts_with("wrote ") && l.contains("kept.exr")) && lines.iter().any(|l| l.starts_with("pass 1: 1 of 4 spp ("))).then_some(())
    });
    assert!(lines.iter().any(|l| l.starts_with("pass ") && l.contains(": 4 of 4 spp (")), "{lines:?}");
    // SAFETY: a signal to our own child process.
    assert_eq!(unsafe { libc::kill(look.child.id() as i32, libc::SIGINT) }, 0);
    let status = poll("the exit after Ctrl-C", || look.child.try_wait().expect("waitable"));
    assert!(status.success(), "{status}");
    let mut err = String::new();
    look.child.stderr.take().expect("piped").read_to_string(&mut err).expect("stderr");
    assert!(err.contains("warning: --open does nothing with --no-web"), "{err}");
}

/// Headless Chromium with one page, driven over the DevTools protocol (a websocket); the
/// browser's process group is killed when dropped.
struct Browser {
    child: Child,
    ws: tungstenite::WebSocket<TcpStream>,
    session: String,
    next_id: u64,
}

impl Drop for Browser {
    fn drop(&mut self) {
        // Closed the browser's way first, so that it ends its renderers and helpers itself.
        self.session.clear();
        self.next_id += 1;
        let close = serde_json::json!({ "id": self.next_id, "method": "Browser.close" });
        if self.ws.send(tungstenite::Message::text(close.to_string())).is_ok() {
            let start = Instant::now();
            while self.child.try_wait().ok().flatten().is_none() && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        // SAFETY: a signal to the process group of our own child (whatever is left of it).
        unsafe { libc::kill(-(self.child.id() as i32), libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

impl Browser {
    /// Starts Chromium (`$CHROMIUM`, else `chromium`) and opens `url` in a new page.
    fn open(url: &str, profile: &Path) -> Browser {
        use std::os::unix::process::CommandExt;
        let program = std::env::var("CHROMIUM").unwrap_or_else(|_| "chromium".into());
        let spawned = Command::new(&program)
            .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run", "--remote-debugging-port=0", "--window-size=1100,760"])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn();
        let mut child = spawned.unwrap_or_else(|e| panic!("cannot start `{program}` ({e}): the browser test needs Chromium; install Debian's `chromium` package (.ci/run does when it is missing) or set CHROMIUM to its path"));
        let (send, lines) = mpsc::channel();
        let err = child.stderr.take().expect("piped");
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let _ = send.send(line);
            }
        });
        let endpoint = poll("Chromium's DevTools address", || lines.try_iter().find_map(|l| l.split("DevTools listening on ").nth(1).map(str::to_string)));
        let host = endpoint.trim_start_matches("ws://").split('/').next().expect("host:port").to_string();
        let stream = TcpStream::connect(&host).expect("connect to DevTools");
        stream.set_read_timeout(Some(DEADLINE)).expect("timeout");
        let (ws, _) = tungstenite::client(endpoint.as_str(), stream).unwrap_or_else(|e| panic!("DevTools handshake: {e}"));
        let mut browser = Browser { child, ws, session: String::new(), next_id: 0 };
        let target = browser.call("Target.createTarget", serde_json::json!({ "url": url }))["targetId"].clone();
        let attached = browser.call("Target.attachToTarget", serde_json::json!({ "targetId": target, "flatten": true }));
        browser.session = attached["sessionId"].as_str().expect("a session").to_string();
        browser
    }

    /// Calls a DevTools method (on the page once attached) and returns its result.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = serde_json::json!({ "id": id, "method": method, "params": params });
        if !self.session.is_empty() {
            message["sessionId"] = Value::String(self.session.clone());
        }
        self.ws.send(tungstenite::Message::text(message.to_string())).expect("send to DevTools");
        loop {
            let reply = self.ws.read().expect("read from DevTools");
            let Ok(text) = reply.to_text() else { continue };
            let v: Value = serde_json::from_str(text).expect("DevTools sends JSON");
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `expression` in the page (awaiting a promise) and returns its value.
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call("Runtime.evaluate", serde_json::json!({ "expression": expression, "returnByValue": true, "awaitPromise": true }));
        assert!(r.get("exceptionDetails").is_none(), "{expression}: {r}");
        r["result"]["value"].clone()
    }

    /// A left click at (x, y) in the page.
    fn click(&mut self, x: f64, y: f64) {
        for kind in ["mousePressed", "mouseReleased"] {
            self.call("Input.dispatchMouseEvent", serde_json::json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }));
        }
    }

    /// Presses the left button at `from`, moves to `to` in steps, and releases it there.
    fn drag(&mut self, from: (f64, f64), to: (f64, f64)) {
        self.call("Input.dispatchMouseEvent", serde_json::json!({ "type": "mousePressed", "x": from.0, "y": from.1, "button": "left", "clickCount": 1 }));
        for k in 1..=5 {
            let t = k as f64 / 5.0;
            let (x, y) = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
            self.call("Input.dispatchMouseEvent", serde_json::json!({ "type": "mouseMoved", "x": x, "y": y, "button": "left", "buttons": 1 }));
        }
        self.call("Input.dispatchMouseEvent", serde_json::json!({ "type": "mouseReleased", "x": to.0, "y": to.1, "button": "left", "clickCount": 1 }));
    }
}

/// The page's image as the browser decoded it: its version and a checksum of its pixels
/// (drawn into a canvas), or null before it has loaded.
const IMAGE_IN_PAGE: &str = r#"(() => {
  const img = document.getElementById("image");
  if (!img || !img.complete || img.naturalWidth === 0) return null;
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let sum = 0;
  for (let i = 0; i < d.length; i++) sum = (sum * 31 + d[i]) % 1000000007;
  return { version: img.dataset.version, sum: sum, mean: d.reduce((a, b) => a + b, 0) / d.length };
})()"#;

fn decode_base64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    digits.chunks(4).flat_map(|q| {
        let n = q.iter().enumerate().fold(0u32, |n, (i, &d)| n | (d as u32) << (18 - 6 * i));
        n.to_be_bytes()[1..q.len()].to_vec()
    }).collect()
}

/// Whether Chromium can be started (`$CHROMIUM`, else `chromium`). A machine with only the
/// Rust toolchain has none, and the README's `cargo test --release` must pass there: the
/// browser test then says it did not run, unless `SHADECUT_REQUIRE_CHROMIUM=1` (set by
/// .ci/run, which installs Chromium) makes a missing browser a failure.
fn chromium_available() -> bool {
    let program = std::env::var("CHROMIUM").unwrap_or_else(|_| "chromium".into());
    let found = Command::new(&program).arg("--version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    if !found {
        assert!(std::env::var("SHADECUT_REQUIRE_CHROMIUM").map_or(true, |v| v != "1"), "SHADECUT_REQUIRE_CHROMIUM=1 but `{program}` does not run: install Debian's `chromium` package or set CHROMIUM to its path");
        eprintln!("the browser test did not run: `{program}` is not installed (install Debian's `chromium`; .ci/run does, and requires it)");
    }
    found
}

#[test]
fn the_page_in_headless_chromium_moves_a_parameter_and_shows_a_broken_shader() {
    if !chromium_available() {
        return;
    }
    let dir = scene_dir("look-browser", 4);
    let look = Look::start(&dir, &["--port", "0"]);
    look.finished_image("the first image");
    let mut browser = Browser::open(&format!("http://{}/", look.addr), &dir.join("profile"));
    let before = poll("the page's first image and its controls", || {
        let controls = browser.eval("document.querySelectorAll('input.param').length");
        let image = browser.eval(IMAGE_IN_PAGE);
        (controls == 2 && !image.is_null()).then_some(image)
    });
    let compiles = look.status()["compiles"].clone();

    // Click near the right end of the `gain` slider's track: the thumb jumps there.
    let rect = browser.eval("(() => { const r = document.querySelector('input.param[data-param=gain]').getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()");
    let r: Vec<f64> = rect.as_array().expect("a rectangle").iter().map(|v| v.as_f64().expect("a number")).collect();
    browser.click(r[0] + 0.9 * r[2], r[1] + r[3] / 2.0);
    // The page's image once it shows the complete progression after the edit.
    let after = poll("the image element to change after the slider moved", || {
        let image = browser.eval(IMAGE_IN_PAGE);
        let s = look.status();
        let complete = s["spp"] == s["target_spp"] && image["version"].as_str() == Some(&s["version"].to_string());
        (!image.is_null() && complete && image["sum"] != before["sum"]).then_some(image)
    });
    assert!(after["mean"].as_f64() > before["mean"].as_f64(), "a larger gain is brighter: {before} -> {after}");
    let status = look.status();
    assert!(status["materials"][0]["params"][1]["value"][0].as_f64().is_some_and(|g| g > 1.0), "{status}");
    assert_eq!(status["compiles"], compiles, "moving a slider compiles nothing");

    save(&dir.join("look.sl"), SHADER_BROKEN.as_bytes());
    let shown = poll("the error text in the page", || {
        let text = browser.eval("Array.from(document.querySelectorAll('#problems pre')).map((p) => p.textContent).join('\\n')");
        text.as_str().filter(|t| t.contains("look.sl:3:17: error") && t.contains("return Kd * * gain;")).map(str::to_string)
    });
    assert!(shown.contains("expected"), "{shown}");
    // The source view marks the broken line, with a caret at its column.
    let marked = poll("the broken line marked in the source view", || {
        let bad = browser.eval("Array.from(document.querySelectorAll('#sources .line.bad')).map((l) => [l.dataset.line, l.textContent]).concat(Array.from(document.querySelectorAll('#sources .caret')).map((c) => c.textContent))");
        bad.as_array().filter(|b| !b.is_empty()).cloned()
    });
    assert_eq!(marked[0][0], "3", "{marked:?}");
    assert!(marked[0][1].as_str().is_some_and(|t| t.contains("return Kd * * gain;")), "{marked:?}");
    assert!(marked.last().and_then(|c| c.as_str()).is_some_and(|c| c.trim_start().starts_with('^') && c.find('^') == Some(3 + 16)), "the caret at column 17: {marked:?}");

    // Back to a good shader, then the slider's revert button: the declared default again, the
    // first image again (the same samples), and no compile.
    save(&dir.join("look.sl"), SHADER.as_bytes());
    poll("the error gone from the page", || browser.eval("document.querySelectorAll('#problems pre').length").as_u64().filter(|&n| n == 0));
    let compiles = look.status()["compiles"].clone();
    browser.eval("document.querySelector('button.revert[data-param=gain]').click()");
    let reverted = poll("the gain back at its default, its image complete", || {
        let image = browser.eval(IMAGE_IN_PAGE);
        let s = look.status();
        let complete = s["spp"] == s["target_spp"] && image["version"].as_str() == Some(&s["version"].to_string());
        (complete && s["materials"][0]["params"][1]["value"][0] == s["materials"][0]["params"][1]["default"][0]).then_some(image)
    });
    assert_eq!(reverted["sum"], before["sum"], "the default's image is the first image");
    assert_eq!(look.status()["compiles"], compiles, "a revert compiles nothing");
    // Dragging across the image orbits the camera: another image, and nothing compiled.
    let rect = browser.eval("(() => { const r = document.getElementById('image').getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()");
    let r: Vec<f64> = rect.as_array().expect("a rectangle").iter().map(|v| v.as_f64().expect("a number")).collect();
    let (cx, cy) = (r[0] + r[2] / 2.0, r[1] + r[3] / 2.0);
    browser.drag((cx, cy), (cx + 60.0, cy));
    let orbited = poll("the orbited view's complete image", || {
        let image = browser.eval(IMAGE_IN_PAGE);
        let s = look.status();
        let complete = s["spp"] == s["target_spp"] && image["version"].as_str() == Some(&s["version"].to_string());
        (complete && s["camera"]["from_page"] == true && image["sum"] != reverted["sum"]).then_some((s, image))
    });
    let (orbited, orbited_image) = orbited;
    assert_eq!(orbited["compiles"], compiles, "an orbit compiles nothing");

    // The AOV menu: the normals instead of the image, nothing compiled.
    browser.eval("(() => { const s = document.getElementById('aov'); s.value = 'normal'; s.dispatchEvent(new Event('change')); })()");
    poll("the normals in the page", || {
        let image = browser.eval(IMAGE_IN_PAGE);
        let s = look.status();
        let complete = s["spp"] == s["target_spp"] && image["version"].as_str() == Some(&s["version"].to_string());
        (complete && s["shown"] == "normal" && s["compiles"] == compiles && image["sum"] != orbited_image["sum"]).then_some(())
    });

    save(&dir.join("look.sl"), SHADER_BROKEN.as_bytes());
    poll("the error text in the page again, for the screenshot", || {
        let text = browser.eval("Array.from(document.querySelectorAll('#problems pre')).map((p) => p.textContent).join('\\n')");
        text.as_str().filter(|t| t.contains("look.sl:3:17: error")).map(str::to_string)
    });
    let shot = browser.call("Page.captureScreenshot", serde_json::json!({ "format": "png" }));
    let png = decode_base64(shot["data"].as_str().expect("a screenshot"));
    assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
    // The README's picture of the page comes from here (copied into docs/ by hand).
    std::fs::write(Path::new(env!("CARGO_TARGET_TMPDIR")).join("look-page.png"), &png).expect("write the screenshot");
}
