//! Which requests the look server lets through to its routes, from their Host and Origin
//! headers (each sent at most once, [`Request::header`]):
//! - the Host header names this server (a loopback name and its port, port 80 when it names
//!   none, as browsers send it), so that another site's page cannot reach it through DNS
//!   rebinding; beyond localhost (`--allow-remote`) its names are not known and any is taken;
//! - an Origin header, if any, is the page of that same Host (`http://HOST`), whatever the
//!   bind, so that another site's page cannot post a parameter or a save. Browsers send one
//!   with every post and every cross-site request; tools that send none are not browsers.

use super::http::{Refusal, Request};

/// The names a server on a loopback address answers to.
const LOOPBACK: [&str; 3] = ["127.0.0.1", "localhost", "[::1]"];

/// The checks of one server.
pub struct Guard {
    pub port: u16,
    /// Any Host header is taken (served beyond localhost).
    pub any_host: bool,
}

impl Guard {
    pub fn check(&self, request: &Request) -> Result<(), Refusal> {
        let host = request.header("host")?;
        let origin = request.header("origin")?;
        if !self.any_host && !host.is_some_and(|h| host_is_ours(h, self.port)) {
            return Err(Refusal::new(403, "the Host header does not name this server"));
        }
        if origin.is_some_and(|o| !origin_is_of(o, host)) {
            return Err(Refusal::new(403, "the Origin header is not this server's page"));
        }
        Ok(())
    }
}

/// A host header's name (lower-case) and port, the port 80 when it names none.
fn authority(text: &str) -> Option<(String, u16)> {
    let text = text.trim().to_ascii_lowercase();
    let (name, port) = match text.strip_prefix('[') {
        // An IPv6 literal: `[::1]` or `[::1]:8765`.
        Some(rest) => {
            let (inside, after) = rest.split_once(']')?;
            (format!("[{inside}]"), if after.is_empty() { None } else { Some(after.strip_prefix(':')?.to_string()) })
        }
        None => match text.rsplit_once(':') {
            Some((name, port)) => (name.to_string(), Some(port.to_string())),
            None => (text.clone(), None),
        },
    };
    let port = match port {
        None => 80,
        Some(p) if !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()) => p.parse().ok()?,
        Some(_) => return None,
    };
    (!name.is_empty() && !name.contains(['/', '@', ' '])).then_some((name, port))
}

/// Whether a Host header names a loopback server on `port`.
fn host_is_ours(host: &str, port: u16) -> bool {
    authority(host).is_some_and(|(name, p)| p == port && LOOPBACK.contains(&name.as_str()))
}

/// Whether an Origin header is the page of `host`: `http://` and the same name and port.
fn origin_is_of(origin: &str, host: Option<&str>) -> bool {
    let origin = origin.trim().to_ascii_lowercase();
    let (Some(page), Some(host)) = (origin.strip_prefix("http://").and_then(authority), host.and_then(authority)) else { return false };
    page == host
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_host_names_a_loopback_name_and_this_port() {
        for host in ["127.0.0.1:8765", "LOCALHOST:8765", "[::1]:8765"] {
            assert!(host_is_ours(host, 8765), "{host}");
        }
        for host in ["127.0.0.1:8766", "attacker.example:8765", "localhost", "localhost:", "localhost:+8765", "[::1]8765", "user@localhost:8765"] {
            assert!(!host_is_ours(host, 8765), "{host}");
        }
    }

    #[test]
    fn a_host_without_a_port_is_on_port_80() {
        for host in ["localhost", "127.0.0.1", "[::1]", "localhost:80"] {
            assert!(host_is_ours(host, 80), "{host}");
        }
        assert!(origin_is_of("http://localhost", Some("localhost:80")));
        assert!(origin_is_of("http://localhost:80", Some("localhost")));
    }

    #[test]
    fn an_origin_is_the_page_of_the_requests_own_host() {
        assert!(origin_is_of("http://studio.example:8765", Some("Studio.Example:8765")));
        assert!(origin_is_of("http://127.0.0.1:8765", Some("127.0.0.1:8765")));
        for origin in ["http://attacker.example:8765", "http://localhost:8765", "https://127.0.0.1:8765", "null", "http://127.0.0.1:8765/x"] {
            assert!(!origin_is_of(origin, Some("127.0.0.1:8765")), "{origin}");
        }
        assert!(!origin_is_of("http://127.0.0.1:8765", None), "no Host to compare with");
    }
}
