//! Content negotiation on `Accept`, as `oxigraph serve` does it: q-values,
//! `type/*` and `*/*`, the most specific range deciding a format's score,
//! and 406 when nothing offered is acceptable. Each format is also known
//! by the other names oxigraph's parsers give it (`application/json` for
//! SPARQL JSON results, `text/xml`, …).

use super::ApiError;
use axum::http::StatusCode;
use oxigraph::io::RdfFormat;
use oxigraph::sparql::results::QueryResultsFormat;

/// A format the server can write, with the media type it is sent as.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Offer<F> {
    pub(crate) media: &'static str,
    pub(crate) format: F,
}

impl<F> Offer<F> {
    pub(crate) const fn new(media: &'static str, format: F) -> Self {
        Self { media, format }
    }
}

/// Formats that oxigraph recognises under more media types than the one
/// we send.
pub(crate) trait Aliased: Copy + PartialEq {
    fn from_media(media: &str) -> Option<Self>;
}

impl Aliased for QueryResultsFormat {
    fn from_media(media: &str) -> Option<Self> {
        Self::from_media_type(media)
    }
}

impl Aliased for RdfFormat {
    fn from_media(media: &str) -> Option<Self> {
        Self::from_media_type(media)
    }
}

impl Aliased for crate::store::ExportFormat {
    fn from_media(media: &str) -> Option<Self> {
        let rdf = RdfFormat::from_media_type(media)?;
        Self::ALL.into_iter().find(|f| f.rdf_format() == rdf)
    }
}

/// How well one media range matches an offer: (specificity, q).
fn score<F: Aliased>(range: &str, offer: &Offer<F>) -> Option<(u8, f32)> {
    let mut parts = range.split(';');
    let media = parts.next().unwrap_or("").trim().to_ascii_lowercase();
    let mut q = 1.0_f32;
    for p in parts {
        if let Some((k, v)) = p.split_once('=') {
            if k.trim().eq_ignore_ascii_case("q") {
                q = v.trim().parse().unwrap_or(0.0);
            }
        }
    }
    let (base, sub) = media.split_once('/')?;
    let offered_base = offer.media.split('/').next().unwrap_or("");
    let specificity = if base == "*" && sub == "*" {
        0
    } else if sub == "*" {
        if base != offered_base {
            return None;
        }
        1
    } else if F::from_media(&media) == Some(offer.format) {
        2
    } else {
        return None;
    };
    Some((specificity, q))
}

/// The offer `accept` prefers; `default` (a media type of `offers`) when
/// there is no `Accept`.
///
/// # Errors
/// 406 when `accept` accepts none of `offers`.
pub(crate) fn negotiate<F: Aliased>(
    accept: Option<&str>,
    offers: &[Offer<F>],
    default: &str,
) -> Result<Offer<F>, ApiError> {
    let fallback = offers
        .iter()
        .find(|o| o.media == default)
        .copied()
        .unwrap_or(offers[0]);
    let Some(accept) = accept.filter(|a| !a.trim().is_empty()) else {
        return Ok(fallback);
    };
    let mut best: Option<(f32, usize)> = None;
    for (i, offer) in offers.iter().enumerate() {
        // The most specific range that matches decides the offer's q.
        let decided = accept
            .split(',')
            .filter_map(|range| score(range, offer))
            .max_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        if let Some((_, q)) = decided.filter(|(_, q)| *q > 0.0) {
            // Ties go to the earlier offer (the server's preference).
            if best.is_none_or(|(b, _)| q > b) {
                best = Some((q, i));
            }
        }
    }
    best.map(|(_, i)| offers[i]).ok_or_else(|| {
        let names: Vec<&str> = offers.iter().map(|o| o.media).collect();
        ApiError::new(
            StatusCode::NOT_ACCEPTABLE,
            format!(
                "the Accept header accepts none of the formats offered: {}",
                names.join(", ")
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const OFFERS: [Offer<QueryResultsFormat>; 3] = [
        Offer::new("application/sparql-results+json", QueryResultsFormat::Json),
        Offer::new("application/sparql-results+xml", QueryResultsFormat::Xml),
        Offer::new("text/csv", QueryResultsFormat::Csv),
    ];

    fn pick(accept: Option<&str>) -> Option<QueryResultsFormat> {
        negotiate(accept, &OFFERS, "application/sparql-results+json")
            .ok()
            .map(|o| o.format)
    }

    #[test]
    fn ranges_q_values_and_aliases_choose_the_format() {
        assert_eq!(pick(None), Some(QueryResultsFormat::Json));
        assert_eq!(pick(Some("text/csv")), Some(QueryResultsFormat::Csv));
        assert_eq!(
            pick(Some("application/json")),
            Some(QueryResultsFormat::Json)
        );
        assert_eq!(
            pick(Some(
                "application/sparql-results+json;q=0.5, application/sparql-results+xml"
            )),
            Some(QueryResultsFormat::Xml)
        );
        assert_eq!(pick(Some("text/*")), Some(QueryResultsFormat::Csv));
        assert_eq!(
            pick(Some("*/*;q=0.1, text/csv;q=0")),
            Some(QueryResultsFormat::Json)
        );
        assert_eq!(pick(Some("image/png")), None);
    }
}
