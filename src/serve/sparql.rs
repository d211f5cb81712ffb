//! The SPARQL 1.1 Protocol (`GET`/`POST /query`, `POST /update`) and the
//! Graph Store Protocol's `GET /store` (export) and `POST /store` (load),
//! with `oxigraph serve`'s routes, media types and status codes, over the
//! store's own [`Store::query_within`], [`Store::update_within`],
//! [`Store::load`] and [`Store::export`] — their depth limits, weight rules
//! and cancellation included.
//!
//! Architecture invariant: no query or update text is built here; the
//! user's text goes to the store as sent.

use super::auth::{self, Write};
use super::negotiate::{Offer, negotiate};
use super::table::poisoned;
use super::{ApiError, Shared, blocking};
use crate::store::{Deadline, ExportFormat, LoadSource, Store, StoreError};
use axum::Router;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, RawQuery, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use oxigraph::io::RdfFormat;
use oxigraph::sparql::QueryResults;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};

pub(crate) fn routes(load_limit: usize) -> Router<Shared> {
    Router::new()
        .route("/query", get(query_get).post(query_post))
        .route("/update", axum::routing::post(update))
        .route(
            "/store",
            get(export)
                .post(load)
                .layer(DefaultBodyLimit::max(load_limit)),
        )
}

/// The request's parameters, from the URL or a form body.
fn params(text: Option<&str>) -> Result<Vec<(String, String)>, ApiError> {
    serde_urlencoded::from_str(text.unwrap_or(""))
        .map_err(|e| ApiError::bad_request(format!("malformed parameters: {e}")))
}

fn param<'a>(params: &'a [(String, String)], name: &str) -> Option<&'a str> {
    params
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

/// `union-default-graph` as `wasn query --union`; a dataset named by
/// parameters is refused (the query's own `FROM` names it).
fn union_of(params: &[(String, String)]) -> Result<bool, ApiError> {
    if ["default-graph-uri", "named-graph-uri"]
        .iter()
        .any(|p| param(params, p).is_some())
    {
        return Err(ApiError::bad_request(
            "default-graph-uri and named-graph-uri are not supported: name the dataset with FROM and FROM NAMED in the query",
        ));
    }
    Ok(param(params, "union-default-graph").is_some())
}

/// The media type of the body, without parameters.
fn content_type(headers: &HeaderMap) -> Result<String, ApiError> {
    let value = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .ok_or_else(|| ApiError::bad_request("No Content-Type given"))?;
    Ok(value
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase())
}

fn unsupported(content_type: &str) -> ApiError {
    ApiError::new(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        format!("No supported content Content-Type given: {content_type}"),
    )
}

fn body_of(body: Result<Bytes, BytesRejection>) -> Result<Bytes, ApiError> {
    body.map_err(|e| ApiError::new(e.status(), e.body_text()))
}

fn utf8(bytes: &[u8]) -> Result<String, ApiError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        ApiError::bad_request(format!(
            "the body is not UTF-8 at byte {}",
            e.utf8_error().valid_up_to()
        ))
    })
}

fn accept(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned)
}

#[utoipa::path(get, path = "/query",
    params(("query" = String, Query, description = "the SPARQL query"),
           ("union-default-graph" = Option<String>, Query, description = "the default graph is every graph")),
    responses((status = 200, description = "results in the negotiated format (SPARQL JSON, XML, CSV, TSV; Turtle, N-Triples, RDF/XML for graphs)"),
              (status = 400, description = "bad SPARQL, with its position"),
              (status = 406, description = "no acceptable format"),
              (status = 503, description = "the query ran out of time and was cancelled"),
              (status = 507, description = "the results are larger than --result-limit")))]
pub(crate) async fn query_get(
    State(state): State<Shared>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let params = params(raw.as_deref())?;
    let text = param(&params, "query")
        .ok_or_else(|| ApiError::bad_request("no query parameter"))?
        .to_owned();
    run_query(state, text, union_of(&params)?, accept(&headers)).await
}

#[utoipa::path(post, path = "/query",
    request_body(content = String, content_type = "application/sparql-query", description = "the query, or query=… as application/x-www-form-urlencoded"),
    responses((status = 200, description = "results in the negotiated format"),
              (status = 400, description = "bad SPARQL"),
              (status = 415, description = "another body type")))]
pub(crate) async fn query_post(
    State(state): State<Shared>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let body = body_of(body)?;
    let mut params = params(raw.as_deref())?;
    let kind = content_type(&headers)?;
    let text = match kind.as_str() {
        "application/sparql-query" => utf8(&body)?,
        "application/x-www-form-urlencoded" => {
            params.extend(self::params(Some(&utf8(&body)?))?);
            param(&params, "query")
                .ok_or_else(|| ApiError::bad_request("no query parameter"))?
                .to_owned()
        }
        other => return Err(unsupported(other)),
    };
    run_query(state, text, union_of(&params)?, accept(&headers)).await
}

const RESULT_OFFERS: [Offer<QueryResultsFormat>; 4] = [
    Offer::new("application/sparql-results+json", QueryResultsFormat::Json),
    Offer::new("application/sparql-results+xml", QueryResultsFormat::Xml),
    Offer::new("text/csv", QueryResultsFormat::Csv),
    Offer::new("text/tab-separated-values", QueryResultsFormat::Tsv),
];

const GRAPH_OFFERS: [Offer<RdfFormat>; 3] = [
    Offer::new("text/turtle", RdfFormat::Turtle),
    Offer::new("application/n-triples", RdfFormat::NTriples),
    Offer::new("application/rdf+xml", RdfFormat::RdfXml),
];

async fn run_query(
    state: Shared,
    text: String,
    union: bool,
    accept: Option<String>,
) -> Result<Response, ApiError> {
    let store = state.store;
    let timeout = state.options.query_timeout;
    let limit = state.options.result_limit;
    blocking(move || {
        let deadline = Deadline::start(timeout)?;
        let results = store.query_within(&text, union, Some(&deadline))?;
        let written = write_results(results, accept.as_deref(), limit);
        match written {
            Err(_) if deadline.expired() => Err(deadline.cancelled().into()),
            other => other,
        }
    })
    .await
}

/// Results past the limit: the marker [`Bounded`] fails with.
#[derive(Debug, thiserror::Error)]
#[error(
    "the results are larger than the limit of {0} bytes (--result-limit): narrow the query or add LIMIT"
)]
struct TooLarge(usize);

/// A buffer that refuses to grow past its limit, so that a query cannot
/// make the server hold more than `--result-limit` of results.
struct Bounded {
    out: Vec<u8>,
    limit: usize,
}

impl std::io::Write for Bounded {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.out.len() + buf.len() > self.limit {
            return Err(std::io::Error::other(TooLarge(self.limit)));
        }
        self.out.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The results in the format `accept` asks for, with its media type, at
/// most `limit` bytes of them.
fn write_results(
    results: QueryResults<'_>,
    accept: Option<&str>,
    limit: usize,
) -> Result<Response, ApiError> {
    let mut out = Bounded {
        out: Vec::new(),
        limit,
    };
    let io = |e: std::io::Error| {
        let status = if e.get_ref().is_some_and(|inner| inner.is::<TooLarge>()) {
            // The representation is more than the server will hold.
            StatusCode::INSUFFICIENT_STORAGE
        } else {
            StatusCode::INTERNAL_SERVER_ERROR
        };
        ApiError::new(status, format!("cannot write the results: {e}"))
    };
    let evaluation =
        |e: oxigraph::sparql::QueryEvaluationError| ApiError::from(StoreError::from(e));
    let media = match results {
        QueryResults::Graph(triples) => {
            let offer = negotiate(accept, &GRAPH_OFFERS, "text/turtle")?;
            let mut w = crate::rdf_io::serializer(offer.format).for_writer(&mut out);
            for t in triples {
                w.serialize_triple(&t.map_err(evaluation)?).map_err(io)?;
            }
            w.finish().map_err(io)?;
            offer.media
        }
        QueryResults::Boolean(b) => {
            let offer = negotiate(accept, &RESULT_OFFERS, "application/sparql-results+json")?;
            QueryResultsSerializer::from_format(offer.format)
                .serialize_boolean_to_writer(&mut out, b)
                .map_err(io)?;
            offer.media
        }
        QueryResults::Solutions(solutions) => {
            let offer = negotiate(accept, &RESULT_OFFERS, "application/sparql-results+json")?;
            let variables = solutions.variables().to_vec();
            let mut w = QueryResultsSerializer::from_format(offer.format)
                .serialize_solutions_to_writer(&mut out, variables)
                .map_err(io)?;
            for s in solutions {
                w.serialize(&s.map_err(evaluation)?).map_err(io)?;
            }
            w.finish().map_err(io)?;
            offer.media
        }
    };
    Ok(([(header::CONTENT_TYPE, media)], out.out).into_response())
}

#[utoipa::path(post, path = "/update",
    request_body(content = String, content_type = "application/sparql-update", description = "the update, or update=… as application/x-www-form-urlencoded"),
    responses((status = 204, description = "applied, atomically"),
              (status = 400, description = "bad SPARQL or a weight rule broken: nothing written"),
              (status = 401, description = "no or a wrong bearer token"),
              (status = 403, description = "the server is read-only")),
    security(("bearer" = [])))]
pub(crate) async fn update(
    State(state): State<Shared>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<StatusCode, ApiError> {
    auth::check(&state, &headers, Write::Store)?;
    let body = body_of(body)?;
    let text = match content_type(&headers)?.as_str() {
        "application/sparql-update" => utf8(&body)?,
        "application/x-www-form-urlencoded" => {
            let params = params(Some(&utf8(&body)?))?;
            param(&params, "update")
                .ok_or_else(|| ApiError::bad_request("no update parameter"))?
                .to_owned()
        }
        other => return Err(unsupported(other)),
    };
    let timeout = state.options.query_timeout;
    blocking(move || {
        let _order = state.learning.lock().map_err(poisoned)?;
        let deadline = Deadline::start(timeout)?;
        state.store.update_within(&text, Some(&deadline))?;
        // Engines cached what the update may have changed.
        state.sessions.wrote();
        Ok(StatusCode::NO_CONTENT)
    })
    .await
}

const STORE_OFFERS: [Offer<ExportFormat>; 4] = [
    Offer::new("text/turtle", ExportFormat::Turtle),
    Offer::new("application/trig", ExportFormat::Trig),
    Offer::new("application/n-quads", ExportFormat::Nquads),
    Offer::new("application/n-triples", ExportFormat::Ntriples),
];

#[utoipa::path(get, path = "/store",
    responses((status = 200, description = "the knowledge base (Turtle, N-Triples) or every graph but the ontology (TriG, N-Quads), as wasn export writes it"),
              (status = 406, description = "no acceptable format")))]
pub(crate) async fn export(
    State(state): State<Shared>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let offer = negotiate(accept(&headers).as_deref(), &STORE_OFFERS, "text/turtle")?;
    let store = state.store;
    blocking(move || {
        let mut out = Vec::new();
        store.export(offer.format, &mut out)?;
        Ok(([(header::CONTENT_TYPE, offer.media)], out).into_response())
    })
    .await
}

#[utoipa::path(post, path = "/store",
    request_body(content = String, content_type = "text/turtle", description = "Turtle, TriG, N-Triples, N-Quads or RDF/XML"),
    responses((status = 204, description = "loaded, atomically"),
              (status = 400, description = "a syntax error or a bad weight, named by line and column: nothing written"),
              (status = 401, description = "no or a wrong bearer token"),
              (status = 403, description = "the server is read-only"),
              (status = 413, description = "the body is larger than --load-limit")),
    security(("bearer" = [])))]
pub(crate) async fn load(
    State(state): State<Shared>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<StatusCode, ApiError> {
    auth::check(&state, &headers, Write::Store)?;
    let body = body_of(body)?;
    if params(raw.as_deref())?.iter().any(|(k, _)| k == "graph") {
        return Err(ApiError::bad_request(
            "POST /store loads into the default graph (or a dataset's graphs): ?graph is not supported",
        ));
    }
    let kind = content_type(&headers)?;
    let format = RdfFormat::from_media_type(&kind).ok_or_else(|| unsupported(&kind))?;
    blocking(move || {
        let _order = state.learning.lock().map_err(poisoned)?;
        load_body(state.store, &body, format)?;
        state.sessions.wrote();
        Ok(StatusCode::NO_CONTENT)
    })
    .await
}

/// One load of the body, as `wasn load` loads one file: every quad or
/// none, weights checked; errors name `POST /store` and the line.
fn load_body(store: &Store, body: &[u8], format: RdfFormat) -> Result<(), StoreError> {
    store.load(vec![LoadSource {
        name: "POST /store".to_owned(),
        reader: Box::new(body),
        format,
    }])?;
    Ok(())
}
