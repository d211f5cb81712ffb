//! HTTP for the remote backend: one POST per request (the SPARQL 1.1
//! Protocol's query and update operations), a read retried with backoff,
//! a write sent once. The operation goes URL-encoded in a form body by
//! default — the one form every SPARQL server accepts (Virtuoso 7.2 keeps
//! a connection open after answering a direct POST) — or directly as
//! `application/sparql-query` / `application/sparql-update`.
//!
//! Architecture invariant: only this file knows the HTTP client; without
//! the `remote` feature every request fails with
//! [`RemoteError::Unsupported`], so the bare library builds without it.

use super::RemoteError;
use std::time::Duration;

/// How an operation travels in its POST (SPARQL 1.1 Protocol, 2.1 and 2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Post {
    /// `query=…` or `update=…`, `application/x-www-form-urlencoded`.
    #[default]
    Form,
    /// The text itself, `application/sparql-query` or
    /// `application/sparql-update`.
    Direct,
}

/// A SPARQL Protocol operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    /// A query.
    Query,
    /// An update.
    Update,
}

impl Operation {
    /// The form parameter and the direct POST's media type.
    fn names(self) -> (&'static str, &'static str) {
        match self {
            Self::Query => ("query", "application/sparql-query"),
            Self::Update => ("update", "application/sparql-update"),
        }
    }
}

/// How requests are sent.
#[derive(Debug, Clone)]
pub struct Http {
    /// How the operation travels.
    pub post: Post,
    /// Attempts for a read (at least 1).
    pub read_attempts: u32,
    /// The wait before the first retry; it doubles after each.
    pub backoff: Duration,
    /// The longest a request may take, answer included.
    pub timeout: Duration,
    #[cfg(feature = "remote")]
    agent: ureq::Agent,
}

/// A request: whether a retry is safe decides the backoff.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A query: nothing changes, so a lost answer is asked again.
    Read,
    /// An update: sent once, since it could have been applied before its
    /// answer was lost.
    Write,
}

impl Http {
    /// A client with `timeout` per request and `read_attempts` tries for a
    /// read.
    #[must_use]
    pub fn new(timeout: Duration, read_attempts: u32, backoff: Duration, post: Post) -> Self {
        Self {
            post,
            read_attempts: read_attempts.max(1),
            backoff,
            timeout,
            #[cfg(feature = "remote")]
            agent: ureq::Agent::config_builder()
                .timeout_global(Some(timeout))
                .timeout_connect(Some(timeout.min(Duration::from_secs(5))))
                .http_status_as_error(false)
                .build()
                .into(),
        }
    }

    /// POSTs the `operation` `text` to `url` (as [`Post`] says) and returns
    /// the answer's body; a read that gets no answer is retried with
    /// backoff, an error status is never retried (the server said no).
    ///
    /// # Errors
    /// [`RemoteError::Unreachable`] after the last attempt,
    /// [`RemoteError::Status`] on an error status.
    pub fn post(
        &self,
        kind: Kind,
        url: &str,
        operation: Operation,
        accept: &str,
        text: &str,
    ) -> Result<Vec<u8>, RemoteError> {
        let (name, direct) = operation.names();

        let (content_type, body) = match self.post {
            Post::Direct => (direct, text.to_owned()),
            Post::Form => (
                "application/x-www-form-urlencoded",
                form(name, text)
                    .map_err(|_| RemoteError::Unsupported("a text no form can carry"))?,
            ),
        };
        let body = body.as_bytes();
        let attempts = match kind {
            Kind::Read => self.read_attempts,
            Kind::Write => 1,
        };
        let mut wait = self.backoff;
        let mut attempt = 1;
        loop {
            match self.send(url, content_type, accept, body) {
                Ok(answer) => return answer,
                Err(source) if attempt >= attempts => {
                    return Err(RemoteError::Unreachable {
                        url: url.to_owned(),
                        attempts: attempt,
                        source,
                    });
                }
                Err(_) => {
                    std::thread::sleep(wait);
                    wait = wait.saturating_mul(2);
                    attempt += 1;
                }
            }
        }
    }

    /// One request: the outer error is the transport's (retried), the
    /// inner the server's answer.
    #[cfg_attr(not(feature = "remote"), allow(dead_code))]
    #[cfg(feature = "remote")]
    fn send(
        &self,
        url: &str,
        content_type: &str,
        accept: &str,
        body: &[u8],
    ) -> Result<Result<Vec<u8>, RemoteError>, Box<dyn std::error::Error + Send + Sync>> {
        let mut response = self
            .agent
            .post(url)
            .header("Content-Type", content_type)
            .header("Accept", accept)
            .send(body)?;
        let status = response.status().as_u16();
        let bytes = response
            .body_mut()
            .with_config()
            .limit(u64::MAX)
            .read_to_vec()?;
        if (200..300).contains(&status) {
            return Ok(Ok(bytes));
        }
        let text = String::from_utf8_lossy(&bytes);
        Ok(Err(RemoteError::Status {
            url: url.to_owned(),
            status,
            body: text.chars().take(400).collect::<String>().trim().to_owned(),
        }))
    }

    #[cfg(not(feature = "remote"))]
    #[expect(clippy::unused_self, reason = "the signature of the real client")]
    fn send(
        &self,
        _url: &str,
        _content_type: &str,
        _accept: &str,
        _body: &[u8],
    ) -> Result<Result<Vec<u8>, RemoteError>, Box<dyn std::error::Error + Send + Sync>> {
        Ok(Err(RemoteError::Unsupported(
            "this build has no HTTP client (the `remote` feature)",
        )))
    }
}

/// `name=text`, URL-encoded as a form body.
#[cfg(feature = "remote")]
fn form(name: &str, text: &str) -> Result<String, serde_urlencoded::ser::Error> {
    serde_urlencoded::to_string([(name, text)])
}

/// Without an HTTP client nothing is sent: the body is not needed.
#[cfg(not(feature = "remote"))]
#[expect(
    clippy::unnecessary_wraps,
    reason = "the signature of the real encoder"
)]
fn form(name: &str, text: &str) -> Result<String, std::convert::Infallible> {
    Ok([name, "=", text].concat())
}

#[cfg(all(test, feature = "remote"))]
mod tests {
    #[test]
    fn a_form_body_carries_the_operation_url_encoded() {
        let body = super::form("query", "SELECT * WHERE { ?s ?p \"a&b=c é\" }").expect("encodes");
        assert_eq!(
            body,
            "query=SELECT+*+WHERE+%7B+%3Fs+%3Fp+%22a%26b%3Dc+%C3%A9%22+%7D"
        );
        let back: Vec<(String, String)> = serde_urlencoded::from_str(&body).expect("decodes");
        assert_eq!(
            back,
            [(
                "query".to_owned(),
                "SELECT * WHERE { ?s ?p \"a&b=c é\" }".to_owned()
            )]
        );
    }

    /// What one POST of `how` puts on the wire: its content type and body,
    /// read by a one-shot listener on a loopback port.
    fn sent(how: super::Post, operation: super::Operation) -> (String, String) {
        use std::io::{BufRead, Read, Write};
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
        let url = format!("http://{}/sparql", listener.local_addr().expect("bound"));
        let server = std::thread::spawn(move || {
            let (stream, _) = listener.accept().expect("a request");
            let mut reader = std::io::BufReader::new(stream);
            let (mut kind, mut length) = (String::new(), 0);
            loop {
                let mut line = String::new();
                reader.read_line(&mut line).expect("a header");
                let line = line.trim_end();
                if line.is_empty() {
                    break;
                }
                if let Some((name, value)) = line.split_once(": ") {
                    match name.to_ascii_lowercase().as_str() {
                        "content-type" => kind = value.to_owned(),
                        "content-length" => length = value.parse().expect("a length"),
                        _ => {}
                    }
                }
            }
            let mut body = vec![0; length];
            reader.read_exact(&mut body).expect("the body");
            let mut stream = reader.into_inner();
            stream
                .write_all(b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\nConnection: close\r\n\r\nok")
                .expect("answered");
            (kind, String::from_utf8(body).expect("text"))
        });
        let http = super::Http::new(
            std::time::Duration::from_secs(5),
            1,
            std::time::Duration::ZERO,
            how,
        );
        let answer = http
            .post(
                super::Kind::Write,
                &url,
                operation,
                "*/*",
                "ASK { ?s ?p \"&\" }",
            )
            .expect("an answer");
        assert_eq!(answer, b"ok");
        server.join().expect("the listener")
    }

    #[test]
    fn an_operation_goes_as_a_form_by_default_or_directly() {
        assert_eq!(super::Post::default(), super::Post::Form);
        assert_eq!(
            sent(super::Post::Form, super::Operation::Query),
            (
                "application/x-www-form-urlencoded".to_owned(),
                "query=ASK+%7B+%3Fs+%3Fp+%22%26%22+%7D".to_owned()
            )
        );
        assert_eq!(
            sent(super::Post::Form, super::Operation::Update).1,
            "update=ASK+%7B+%3Fs+%3Fp+%22%26%22+%7D"
        );
        assert_eq!(
            sent(super::Post::Direct, super::Operation::Update),
            (
                "application/sparql-update".to_owned(),
                "ASK { ?s ?p \"&\" }".to_owned()
            )
        );
    }
}
