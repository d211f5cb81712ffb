//! Who may write: the bearer token, compared in constant time, and the
//! token file, which must not be readable by everyone.
//!
//! Without a token the server is read-only for SPARQL update and loads
//! (as `oxigraph serve-read-only` answers: 403); robot sessions still
//! write their episodes, on the loopback address the server binds by
//! default. With a token every write needs it, sessions included.
//! `--read-only` refuses every write.

use super::{ApiError, State};
use axum::http::{HeaderMap, StatusCode, header};
use std::path::Path;
use subtle::ConstantTimeEq;

/// What a request would write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Write {
    /// A robot session's episode and learning.
    Session,
    /// A SPARQL update or a load.
    Store,
}

/// Whether the request may write.
///
/// # Errors
/// 403 when the server is read-only (for this kind of write), 401 when
/// the token is missing or wrong.
pub(crate) fn check(state: &State, headers: &HeaderMap, write: Write) -> Result<(), ApiError> {
    if state.options.read_only {
        return Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "the server is read-only (--read-only)",
        ));
    }
    let Some(token) = &state.options.token else {
        return match write {
            Write::Session => Ok(()),
            Write::Store => Err(ApiError::new(
                StatusCode::FORBIDDEN,
                "the server is read-only for updates and loads: start it with --token-file",
            )),
        };
    };
    let given = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    match given {
        None => Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "this request writes: send Authorization: Bearer <token>",
        )),
        // Constant time: the comparison takes as long wherever the first
        // wrong byte is (subtle; a length difference is not secret).
        Some(given) if bool::from(given.as_bytes().ct_eq(token.as_bytes())) => Ok(()),
        Some(_) => Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "the bearer token is wrong",
        )),
    }
}

/// Errors of reading a token file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TokenError {
    /// The file cannot be read.
    #[error("{path}: cannot read the token file")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Others may read it.
    #[error("{path}: the token file is readable by others (mode {mode:o}): chmod 600 it")]
    Readable {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// It holds no token.
    #[error("{path}: the token file is empty")]
    Empty {
        /// The file.
        path: String,
    },
}

/// The token in `path` (its first line, trimmed).
///
/// # Errors
/// When the file cannot be read, is readable by group or others, or is
/// empty.
pub fn read_token(path: &Path) -> Result<String, TokenError> {
    let name = path.display().to_string();
    let io = |source| TokenError::Io {
        path: name.clone(),
        source,
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_err(io)?.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            return Err(TokenError::Readable { path: name, mode });
        }
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    let token = text.lines().next().unwrap_or("").trim().to_owned();
    if token.is_empty() {
        return Err(TokenError::Empty { path: name });
    }
    Ok(token)
}
