//! HTTP for the remote backend: one POST per request (the SPARQL 1.1
//! Protocol's query and update operations), a read retried with backoff,
//! a write sent once.
//!
//! Architecture invariant: only this file knows the HTTP client; without
//! the `remote` feature every request fails with
//! [`RemoteError::Unsupported`], so the bare library builds without it.

use super::RemoteError;
use std::time::Duration;

/// How requests are sent.
#[derive(Debug, Clone)]
pub struct Http {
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
    pub fn new(timeout: Duration, read_attempts: u32, backoff: Duration) -> Self {
        Self {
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

    /// POSTs `body` as `content_type` to `url` and returns the answer's
    /// body; a read that gets no answer is retried with backoff, an error
    /// status is never retried (the server said no).
    ///
    /// # Errors
    /// [`RemoteError::Unreachable`] after the last attempt,
    /// [`RemoteError::Status`] on an error status.
    pub fn post(
        &self,
        kind: Kind,
        url: &str,
        content_type: &str,
        accept: &str,
        body: &[u8],
    ) -> Result<Vec<u8>, RemoteError> {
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
