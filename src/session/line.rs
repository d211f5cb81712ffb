//! Request lines read as bytes with a bound: a line that is too long or not
//! UTF-8 becomes a refusal the session answers, never the end of the
//! session, and no line is held beyond the bound.
//!
//! Architecture invariant: at most `limit + 1` bytes of one line are held;
//! the rest of an over-long line is read and dropped up to its newline.

use super::SessionError;
use std::io::{self, BufRead};

/// The longest request line accepted, in bytes (1 MiB).
pub const LINE_LIMIT: usize = 1 << 20;

/// Reads the next line of `reader`, without its line end (`\n` or `\r\n`).
/// `None` at the end of the input; `Some(Err(…))` for a line that is longer
/// than `limit` bytes ([`SessionError::LineTooLong`]) or not UTF-8
/// ([`SessionError::NotUtf8`]), which the caller answers and goes on.
///
/// # Errors
/// When reading fails.
///
/// # Complexity
/// O(line length) time, O(min(line length, `limit`)) memory.
///
/// # Example
/// ```
/// use wasn::session::read_line;
/// let mut input: &[u8] = b"{\"op\":\"status\"}\n\xff\n";
/// assert_eq!(read_line(&mut input, 64)?.unwrap()?, "{\"op\":\"status\"}");
/// assert!(read_line(&mut input, 64)?.unwrap().is_err());
/// assert!(read_line(&mut input, 64)?.is_none());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_line(
    reader: &mut impl BufRead,
    limit: usize,
) -> io::Result<Option<Result<String, SessionError>>> {
    let mut line = Vec::new();
    let mut length = 0usize;
    let mut ended = false;
    loop {
        let available = match reader.fill_buf() {
            Ok(a) => a,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if available.is_empty() {
            break;
        }
        let (chunk, used) = match available.iter().position(|b| *b == b'\n') {
            Some(i) => {
                ended = true;
                (&available[..i], i + 1)
            }
            None => (available, available.len()),
        };
        length = length.saturating_add(chunk.len());
        if length <= limit {
            line.extend_from_slice(chunk);
        } else {
            // Over the bound: keep counting, hold nothing more.
            line = Vec::new();
        }
        reader.consume(used);
        if ended {
            break;
        }
    }
    if !ended && length == 0 {
        return Ok(None);
    }
    if length > limit {
        return Ok(Some(Err(SessionError::LineTooLong { length, limit })));
    }
    if line.last() == Some(&b'\r') {
        line.pop();
    }
    Ok(Some(String::from_utf8(line).map_err(|e| {
        SessionError::NotUtf8 {
            source: e.utf8_error(),
        }
    })))
}

/// Refuses what the derived parse lets through in a request object: a key
/// given twice (the last would win, silently) and a field on `status`,
/// which has none (serde ignores the fields of a unit variant).
///
/// # Errors
/// The first such key, as a malformed request.
pub(super) fn strict_keys(line: &str) -> Result<(), serde_json::Error> {
    serde_json::from_str::<Keys>(line).map(drop)
}

struct Keys;

impl<'de> serde::Deserialize<'de> for Keys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(KeysVisitor)
    }
}

struct KeysVisitor;

impl<'de> serde::de::Visitor<'de> for KeysVisitor {
    type Value = Keys;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a request object")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Keys, A::Error> {
        use serde::de::Error;
        let mut seen: Vec<String> = Vec::new();
        let mut status = false;
        while let Some(key) = map.next_key::<String>()? {
            let value: serde_json::Value = map.next_value()?;
            if seen.contains(&key) {
                return Err(A::Error::custom(format!("duplicate field `{key}`")));
            }
            status |= key == "op" && value == "status";
            seen.push(key);
        }
        match seen.iter().find(|k| *k != "op" && *k != "request_id") {
            Some(key) if status => Err(A::Error::custom(format!(
                "unknown field `{key}`: status has no fields"
            ))),
            _ => Ok(Keys),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_twice_and_a_field_on_status_are_refused() {
        for (line, said) in [
            (r#"{"op":"goal","op":"status"}"#, "duplicate field `op`"),
            (
                r#"{"op":"status","verbose":true}"#,
                "unknown field `verbose`",
            ),
        ] {
            let e = strict_keys(line).err().map(|e| e.to_string());
            assert!(
                e.as_deref().is_some_and(|e| e.contains(said)),
                "{line}: {e:?}"
            );
        }
        assert!(strict_keys(r#"{"op":"status","request_id":"a"}"#).is_ok());
        assert!(strict_keys(r#"{"op":"outcome","success":true}"#).is_ok());
    }

    fn lines(input: &[u8], limit: usize) -> Vec<Result<String, String>> {
        let mut reader = io::BufReader::with_capacity(4, input);
        let mut out = Vec::new();
        while let Some(line) = read_line(&mut reader, limit).expect("reading a slice") {
            out.push(line.map_err(|e| e.to_string()));
        }
        out
    }

    #[test]
    fn lines_split_on_newlines_with_or_without_a_last_one() {
        assert_eq!(
            lines(b"ab\r\ncd\n\nef", 8),
            [
                Ok("ab".into()),
                Ok("cd".into()),
                Ok(String::new()),
                Ok("ef".into())
            ]
        );
        assert!(lines(b"", 8).is_empty());
    }

    #[test]
    fn an_over_long_line_is_refused_and_the_next_one_read() {
        let got = lines(b"0123456789abc\nok\n", 8);
        assert_eq!(got.len(), 2);
        assert!(matches!(&got[0], Err(m) if m.contains("13 bytes") && m.contains("8")));
        assert_eq!(got[1], Ok("ok".into()));
        assert_eq!(lines(b"12345678\n", 8), [Ok("12345678".into())]);
    }

    #[test]
    fn invalid_utf8_is_refused_with_its_position() {
        let got = lines(b"ab\xffcd\nok\n", 64);
        assert!(matches!(&got[0], Err(m) if m.contains("not UTF-8") && m.contains("byte 2")));
        assert_eq!(got[1], Ok("ok".into()));
    }
}
