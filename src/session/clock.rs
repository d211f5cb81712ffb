//! Time stamps and episode IRIs: the session's only reads of the clock
//! (tests and replays replace it with [`super::Session::with_clock`]).

use oxigraph::model::NamedNode;

/// The current time as `xsd:dateTime` (UTC, millisecond precision).
#[must_use]
pub fn now() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs();
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// A fresh episode IRI: the request time, the clock's nanoseconds and the
/// process id, so two sessions on one store never mint the same one; after
/// `prefix` (`urn:wasn:episode:ROBOT:`) when the store names its robot, so
/// two robots of a fleet never write the same graph.
pub(super) fn episode_iri(time: &str, prefix: Option<&str>) -> NamedNode {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let stamp: String = time.chars().filter(char::is_ascii_digit).collect();
    NamedNode::new_unchecked(format!(
        "{}{stamp}-{:x}-{}",
        prefix.unwrap_or("urn:wasn:episode:"),
        nanos & 0xffff_ffff,
        std::process::id()
    ))
}
