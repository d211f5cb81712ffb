//! `GET /health` and `GET /metrics`: request counts by route, method and
//! status, the engines new sessions got (built or handed on), and the latency of session requests (a goal's deliberation and
//! first cycle, an observation's cycle, an outcome's learning) as
//! Prometheus histograms, in the Prometheus text format.

use super::Shared;
use axum::Router;
use axum::extract::{MatchedPath, Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Upper bounds of the latency buckets, in seconds.
const BUCKETS: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];

#[derive(Default, Clone)]
struct Histogram {
    /// Observations at or below each bound of [`BUCKETS`].
    counts: [u64; BUCKETS.len()],
    count: u64,
    sum: f64,
}

impl Histogram {
    fn add(&mut self, took: Duration) {
        let seconds = took.as_secs_f64();
        for (count, bound) in self.counts.iter_mut().zip(BUCKETS) {
            if seconds <= bound {
                *count += 1;
            }
        }
        self.count += 1;
        self.sum += seconds;
    }

    /// The series of histogram `name`, with `labels` (`op="goal",` or
    /// empty) before `le`.
    fn write(&self, out: &mut String, name: &str, labels: &str) {
        for (count, bound) in self.counts.iter().zip(BUCKETS) {
            let _ = writeln!(out, "{name}_bucket{{{labels}le=\"{bound}\"}} {count}");
        }
        let _ = writeln!(out, "{name}_bucket{{{labels}le=\"+Inf\"}} {}", self.count);
        let labels = labels.trim_end_matches(',');
        let labels = if labels.is_empty() {
            String::new()
        } else {
            format!("{{{labels}}}")
        };
        let _ = writeln!(out, "{name}_sum{labels} {}", self.sum);
        let _ = writeln!(out, "{name}_count{labels} {}", self.count);
    }
}

/// The counters.
#[derive(Default)]
pub(crate) struct Metrics {
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    cycles: Mutex<BTreeMap<&'static str, Histogram>>,
    /// The engine's time on each request's detections (`Engine::last_frame`).
    frames: Mutex<Histogram>,
    /// Engines built for new sessions, and engines handed on to them.
    engines: [AtomicU64; 2],
}

impl Metrics {
    /// Counts the engine of a new session.
    pub(crate) fn engine(&self, handed_on: bool) {
        self.engines[usize::from(handed_on)].fetch_add(1, Ordering::Relaxed);
    }

    /// Records one session request of `op` that took `took`.
    pub(crate) fn cycle(&self, op: &'static str, took: Duration) {
        if let Ok(mut cycles) = self.cycles.lock() {
            cycles.entry(op).or_default().add(took);
        }
    }

    /// Records the engine's time on one request's detections.
    pub(crate) fn frame(&self, took: Duration) {
        if let Ok(mut h) = self.frames.lock() {
            h.add(took);
        }
    }

    fn request(&self, route: String, method: String, status: u16) {
        if let Ok(mut requests) = self.requests.lock() {
            *requests.entry((route, method, status)).or_default() += 1;
        }
    }

    /// The Prometheus text exposition.
    fn render(&self) -> String {
        let mut out = String::new();
        out.push_str(
            "# HELP wasn_http_requests_total HTTP requests by route, method and status.\n",
        );
        out.push_str("# TYPE wasn_http_requests_total counter\n");
        if let Ok(requests) = self.requests.lock() {
            for ((route, method, status), n) in requests.iter() {
                let _ = writeln!(
                    out,
                    "wasn_http_requests_total{{route=\"{route}\",method=\"{method}\",status=\"{status}\"}} {n}"
                );
            }
        }
        out.push_str("# HELP wasn_engines_total Engines of new sessions: built, or handed on by a finished session.\n");
        out.push_str("# TYPE wasn_engines_total counter\n");
        for (source, n) in ["built", "handed_on"].iter().zip(&self.engines) {
            let _ = writeln!(
                out,
                "wasn_engines_total{{source=\"{source}\"}} {}",
                n.load(Ordering::Relaxed)
            );
        }
        out.push_str("# HELP wasn_cycle_seconds Time to answer a session request, by op.\n");
        out.push_str("# TYPE wasn_cycle_seconds histogram\n");
        if let Ok(cycles) = self.cycles.lock() {
            for (op, h) in cycles.iter() {
                h.write(&mut out, "wasn_cycle_seconds", &format!("op=\"{op}\","));
            }
        }
        out.push_str("# HELP wasn_detection_frame_seconds Time the engine spent checking and grounding a request's detections.\n");
        out.push_str("# TYPE wasn_detection_frame_seconds histogram\n");
        if let Ok(h) = self.frames.lock() {
            h.write(&mut out, "wasn_detection_frame_seconds", "");
        }
        out
    }
}

/// Counts every request under its route pattern (`/sessions/{id}`, not
/// the id: the label set stays bounded).
pub(crate) async fn count(State(state): State<Shared>, request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_owned(), |p| p.as_str().to_owned());
    let method = request.method().as_str().to_owned();
    let response = next.run(request).await;
    state
        .metrics
        .request(route, method, response.status().as_u16());
    response
}

pub(crate) fn routes() -> Router<Shared> {
    Router::new()
        .route("/health", get(health))
        .route("/metrics", get(metrics))
}

#[utoipa::path(get, path = "/health", responses((status = 200, description = "the server answers and its store is readable")))]
pub(crate) async fn health(State(state): State<Shared>) -> Response {
    let store = state.store;
    let quads = super::blocking(move || Ok(store.len()?)).await;
    match quads {
        Ok(quads) => {
            axum::Json(serde_json::json!({ "status": "ok", "quads": quads })).into_response()
        }
        Err(e) => e.into_response(),
    }
}

#[utoipa::path(get, path = "/metrics", responses((status = 200, description = "Prometheus text format")))]
pub(crate) async fn metrics(State(state): State<Shared>) -> Response {
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        state.metrics.render(),
    )
        .into_response()
}
