//! The errors of a remote SPARQL endpoint: down, slow, or refusing.

/// Why a request to a remote SPARQL endpoint failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RemoteError {
    /// No answer: refused connection, timeout, broken transfer. A read was
    /// retried `attempts` times first; a write is never retried (it could
    /// have been applied before the answer was lost).
    #[error(
        "the SPARQL endpoint {url} does not answer ({attempts} attempt(s)); is the server running?"
    )]
    Unreachable {
        /// The endpoint.
        url: String,
        /// How many requests were sent.
        attempts: u32,
        /// The transport's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The server answered with an error status.
    #[error("the SPARQL endpoint {url} answered {status}: {body}")]
    Status {
        /// The endpoint.
        url: String,
        /// The HTTP status.
        status: u16,
        /// The start of the server's message.
        body: String,
    },
    /// The answer is no SPARQL result the parser reads.
    #[error("the SPARQL endpoint {url} sent results that do not parse")]
    Results {
        /// The endpoint.
        url: String,
        /// The parser's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An outcome that could not be written and was kept on disk.
    #[error("the write was kept in {path} and is re-sent at the next start: {cause}")]
    Spooled {
        /// The spool file.
        path: String,
        /// Why the write failed.
        cause: Box<RemoteError>,
    },
    /// The server's ontology graph weighs its couplings in the other
    /// store profile: another robot wrote the wASN there as the other
    /// one, and reading it as this one would see no weight.
    #[error(
        "the server at {url} holds the wASN in another store profile than --store-profile {profile} (one server, one profile)"
    )]
    OtherProfile {
        /// The endpoint.
        url: String,
        /// This store's profile.
        profile: &'static str,
    },
    /// Something the remote backend does not do.
    #[error("not available on a remote store: {0}")]
    Unsupported(&'static str),
}
