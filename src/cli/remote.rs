//! `wasn query --server URL` and `wasn export --server URL`: the same
//! commands against a running `wasn serve` (its SPARQL 1.1 Protocol and
//! `GET /store`), for a store the server holds. Results come back in the
//! format asked for and are written as they came; the table is made here
//! from SPARQL JSON, as for a local query.

use super::args::ResultFormat;
use super::kb::write_results;
use anyhow::{Context, Result, bail};
use oxigraph::sparql::QueryResults;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsParser};
use std::io::Write;
use std::path::Path;
use wasn::store::ExportFormat;

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

/// The body of a 2xx reply, or the server's error as the error.
fn body(url: &str, mut reply: ureq::http::Response<ureq::Body>) -> Result<(String, Vec<u8>)> {
    let status = reply.status();
    let kind = reply
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_owned();
    let bytes = reply
        .body_mut()
        .with_config()
        .limit(u64::MAX)
        .read_to_vec()
        .with_context(|| format!("{url}: cannot read the reply"))?;
    if !status.is_success() {
        let message = serde_json::from_slice::<serde_json::Value>(&bytes)
            .ok()
            .and_then(|v| v["error"].as_str().map(str::to_owned))
            .unwrap_or_else(|| String::from_utf8_lossy(&bytes).into_owned());
        bail!("{url}: {status}: {message}");
    }
    Ok((kind, bytes))
}

/// `wasn query --server URL`.
pub fn query(
    server: &str,
    text: &str,
    union: bool,
    format: ResultFormat,
    out: &mut dyn Write,
) -> Result<bool> {
    let media = match format {
        ResultFormat::Table | ResultFormat::Json => "application/sparql-results+json",
        ResultFormat::Csv => "text/csv",
        ResultFormat::Tsv => "text/tab-separated-values",
        ResultFormat::Xml => "application/sparql-results+xml",
    };
    let base = server.trim_end_matches('/');
    let url = if union {
        format!("{base}/query?union-default-graph")
    } else {
        format!("{base}/query")
    };
    let reply = agent()
        .post(&url)
        .header("Content-Type", "application/sparql-query")
        // Graph results (CONSTRUCT, DESCRIBE) come as Turtle, as locally.
        .header("Accept", format!("{media}, text/turtle;q=0.5"))
        .send(text)
        .with_context(|| format!("cannot reach {url}"))?;
    let (kind, bytes) = body(&url, reply)?;
    if matches!(format, ResultFormat::Table) && !kind.starts_with("text/turtle") {
        let parsed = QueryResultsParser::from_format(QueryResultsFormat::Json)
            .for_reader(bytes.as_slice())
            .with_context(|| format!("{url}: the results are not SPARQL JSON"))?;
        write_results(QueryResults::from(parsed), format, out)?;
    } else {
        out.write_all(&bytes)?;
    }
    Ok(true)
}

/// `wasn export --server URL`.
pub fn export(
    server: &str,
    format: ExportFormat,
    output: Option<&Path>,
    out: &mut dyn Write,
) -> Result<bool> {
    let url = format!("{}/store", server.trim_end_matches('/'));
    let reply = agent()
        .get(&url)
        .header("Accept", format.rdf_format().media_type())
        .call()
        .with_context(|| format!("cannot reach {url}"))?;
    let (_, bytes) = body(&url, reply)?;
    match output {
        Some(path) => std::fs::write(path, bytes)
            .with_context(|| format!("cannot write {}", path.display()))?,
        None => out.write_all(&bytes)?,
    }
    Ok(true)
}
