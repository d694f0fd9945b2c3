//! The look server's HTTP/1.1, by hand over `std::net`: one request per connection, read under
//! caps on its head ([`MAX_HEAD`]) and body ([`MAX_BODY`]) and a deadline on the whole of it,
//! then one reply and the connection closed. httparse (hyper's parser) reads the head once it
//! is complete. Why not a server crate: tiny_http, which served the page before, read a
//! request's line and headers with no cap before the handler saw them (one endless header line
//! grew the process to 1.6 GB), had no timeouts and one thread per connection with no cap; the
//! page needs a handful of small requests, which this file serves in bounded memory and time.

use std::io::{self, ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::time::{Duration, Instant};

/// The most a request's line and headers may take together.
pub const MAX_HEAD: usize = 64 << 10;

/// The most a request's body may take (a parameter edit is a few dozen bytes).
pub const MAX_BODY: usize = 16 << 10;

/// The most header lines a request may have.
const MAX_HEADERS: usize = 64;

/// How much of what a client still sends after its reply is read (and dropped) before closing.
const DRAIN_BYTES: usize = 1 << 20;

/// One request, read whole.
pub struct Request {
    pub method: String,
    /// The path and query, ASCII.
    pub target: String,
    /// Lower-case names; values as sent (bytes that are not UTF-8 replaced).
    headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

/// A request refused with a status code, and why (the reply's text).
#[derive(Debug, PartialEq)]
pub struct Refusal {
    pub code: u16,
    pub why: String,
}

impl Refusal {
    pub fn new(code: u16, why: impl Into<String>) -> Refusal {
        Refusal { code, why: why.into() }
    }
}

/// What reading gave instead of a request.
pub enum Unread {
    /// The client closed before sending anything (or the connection failed): no one to answer.
    Gone,
    Refused(Refusal),
}

impl From<Refusal> for Unread {
    fn from(r: Refusal) -> Unread {
        Unread::Refused(r)
    }
}

impl Request {
    /// The value of header `name` (lower-case), if sent; sent twice, it is refused: which of
    /// two Host or Content-Length headers counts is where a proxy and a server disagree.
    pub fn header(&self, name: &str) -> Result<Option<&str>, Refusal> {
        let mut values = self.headers.iter().filter(|(n, _)| n == name).map(|(_, v)| v.as_str());
        let first = values.next();
        if values.next().is_some() {
            return Err(Refusal::new(400, format!("the {name} header is sent more than once")));
        }
        Ok(first)
    }

    /// The path, without the query.
    pub fn path(&self) -> &str {
        self.target.split_once('?').map_or(&self.target, |(path, _)| path)
    }
}

/// Reads one request from `stream`, all of it before `deadline`.
pub fn read_request(stream: &mut TcpStream, deadline: Instant) -> Result<Request, Unread> {
    let mut buf = Vec::new();
    let mut scanned = 0;
    let head_len = loop {
        if let Some(end) = head_end(&buf, scanned) {
            break end;
        }
        scanned = buf.len();
        if buf.len() >= MAX_HEAD {
            return Err(Refusal::new(431, format!("the request line and headers are longer than {} KiB", MAX_HEAD >> 10)).into());
        }
        if read_some(stream, &mut buf, MAX_HEAD, deadline)? == 0 {
            return Err(if buf.is_empty() { Unread::Gone } else { Refusal::new(400, "the request ended inside its header").into() });
        }
    };
    let mut request = parse_head(&buf[..head_len])?;
    let length = body_length(&request)?;
    let mut body = buf.split_off(head_len);
    body.truncate(length);
    while body.len() < length {
        if read_some(stream, &mut body, length, deadline)? == 0 {
            return Err(Refusal::new(400, format!("the body ended after {} of its {length} bytes (Content-Length)", body.len())).into());
        }
    }
    request.body = body;
    Ok(request)
}

/// Where the head ends (after its blank line), if it has; `buf[..scanned]` is known not to
/// hold the end (so a head sent a byte at a time is scanned once, not once per byte).
fn head_end(buf: &[u8], scanned: usize) -> Option<usize> {
    let from = scanned.saturating_sub(3);
    let crlf = buf[from..].windows(4).position(|w| w == b"\r\n\r\n").map(|i| i + 4);
    let lf = buf[from..].windows(2).position(|w| w == b"\n\n").map(|i| i + 2);
    crlf.into_iter().chain(lf).min().map(|end| from + end)
}

/// Reads more bytes into `buf`, to at most `up_to` in all, waiting no later than `deadline`;
/// the count (0: the client closed its side).
fn read_some(stream: &mut TcpStream, buf: &mut Vec<u8>, up_to: usize, deadline: Instant) -> Result<usize, Unread> {
    let mut chunk = [0u8; 4096];
    let want = chunk.len().min(up_to.saturating_sub(buf.len()));
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return Err(too_slow());
        }
        match stream.read(&mut chunk[..want]) {
            Ok(n) => {
                buf.extend_from_slice(&chunk[..n]);
                return Ok(n);
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => return Err(too_slow()),
            Err(_) => return Err(Unread::Gone),
        }
    }
}

fn too_slow() -> Unread {
    Refusal::new(408, "the request did not arrive in time").into()
}

fn parse_head(head: &[u8]) -> Result<Request, Refusal> {
    let mut slots = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut parsed = httparse::Request::new(&mut slots);
    match parsed.parse(head) {
        Ok(httparse::Status::Complete(_)) => {}
        Ok(httparse::Status::Partial) => return Err(Refusal::new(400, "the request's header is incomplete")),
        Err(httparse::Error::TooManyHeaders) => return Err(Refusal::new(431, format!("more than {MAX_HEADERS} headers"))),
        // A path that is not UTF-8 is a token error too.
        Err(e) => return Err(Refusal::new(400, format!("not an HTTP/1.1 request ({e}); a path must be ASCII, other characters percent-encoded"))),
    }
    let target = parsed.path.unwrap_or_default();
    if !target.is_ascii() {
        return Err(Refusal::new(400, "the path must be ASCII (other characters percent-encoded)"));
    }
    let headers = parsed.headers.iter().map(|h| (h.name.to_ascii_lowercase(), String::from_utf8_lossy(h.value).trim().to_string())).collect();
    Ok(Request { method: parsed.method.unwrap_or_default().to_string(), target: target.to_string(), headers, body: Vec::new() })
}

/// The body's length from Content-Length (none: no body); over [`MAX_BODY`] it is refused
/// before any of it is read.
fn body_length(request: &Request) -> Result<usize, Refusal> {
    if request.header("transfer-encoding")?.is_some() {
        return Err(Refusal::new(501, "a body must be sent with Content-Length, not Transfer-Encoding"));
    }
    let Some(text) = request.header("content-length")? else { return Ok(0) };
    let length: u64 = text.parse().map_err(|_| Refusal::new(400, format!("Content-Length `{text}` is not a number of bytes")))?;
    if length > MAX_BODY as u64 {
        return Err(Refusal::new(413, format!("the body is larger than {} KiB", MAX_BODY >> 10)));
    }
    Ok(length as usize)
}

fn reason(code: u16) -> &'static str {
    match code {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        409 => "Conflict",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        501 => "Not Implemented",
        503 => "Service Unavailable",
        _ => "",
    }
}

/// A reply's status line and headers; without a length the body ends where the connection does.
pub fn head(code: u16, content_type: &str, length: Option<usize>) -> String {
    let length = length.map_or(String::new(), |n| format!("Content-Length: {n}\r\n"));
    format!("HTTP/1.1 {code} {}\r\nContent-Type: {content_type}\r\n{length}Cache-Control: no-store\r\nConnection: close\r\n\r\n", reason(code))
}

/// Writes a whole reply (the stream's write timeout applies).
pub fn reply(stream: &mut TcpStream, code: u16, content_type: &str, body: &[u8]) -> io::Result<()> {
    let mut bytes = head(code, content_type, Some(body.len())).into_bytes();
    bytes.extend_from_slice(body);
    stream.write_all(&bytes)?;
    stream.flush()
}

/// Ends the exchange: our side is shut, then what the client still sends is read and dropped
/// for up to `within`, since closing with bytes unread resets the connection, and a reset can
/// discard the reply before the client reads it (a refusal comes before the request's end).
pub fn close(mut stream: TcpStream, within: Duration) {
    let _ = stream.shutdown(Shutdown::Write);
    let deadline = Instant::now() + within;
    let mut sink = [0u8; 4096];
    let mut drained = 0;
    while drained < DRAIN_BYTES {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return;
        }
        match stream.read(&mut sink) {
            Ok(0) => return,
            Ok(n) => drained += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Request, Refusal> {
        parse_head(text.as_bytes())
    }

    #[test]
    fn a_head_ends_at_its_blank_line() {
        let head = b"GET / HTTP/1.1\r\nHost: a\r\n\r\nbody";
        assert_eq!(head_end(head, 0), Some(27));
        assert_eq!(head_end(head, 25), Some(27), "the end across the scanned part's edge");
        assert_eq!(head_end(b"GET / HTTP/1.0\n\nbody", 0), Some(16));
        assert_eq!(head_end(b"GET / HTTP/1.1\r\nHost: a\r\n", 0), None);
    }

    #[test]
    fn headers_are_read_once_each() {
        let r = parse("POST /param?x=1 HTTP/1.1\r\nHOST: a:1\r\nContent-Length: 3\r\n\r\n").expect("a request");
        assert_eq!((r.method.as_str(), r.path()), ("POST", "/param"));
        assert_eq!(r.header("host"), Ok(Some("a:1")));
        assert_eq!(body_length(&r), Ok(3));
        let twice = parse("GET / HTTP/1.1\r\nHost: a\r\nhost: b\r\n\r\n").expect("a request");
        assert_eq!(twice.header("host").map_err(|e| e.code), Err(400));
    }

    #[test]
    fn lengths_and_codings_are_checked() {
        let length = |v: &str| body_length(&parse(&format!("POST / HTTP/1.1\r\nContent-Length: {v}\r\n\r\n")).expect("a request")).map_err(|e| e.code);
        assert_eq!(length("16384"), Ok(MAX_BODY));
        assert_eq!(length("16385"), Err(413));
        assert_eq!(length("-1"), Err(400));
        let chunked = parse("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n").expect("a request");
        assert_eq!(body_length(&chunked).map_err(|e| e.code), Err(501));
    }

    #[test]
    fn a_path_must_be_ascii() {
        assert_eq!(parse("GET /caf\u{e9} HTTP/1.1\r\n\r\n").err().map(|e| e.code), Some(400));
        assert_eq!(parse_head(b"GET /caf\xe9 HTTP/1.1\r\n\r\n").err().map(|e| e.code), Some(400));
    }
}
