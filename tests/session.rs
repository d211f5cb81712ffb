//! The session as a robot relies on it: resuming an episode that
//! can no longer be replayed abandons it and goes on; a retried request is
//! answered again without being applied twice; `status` says what the
//! session is doing; responses have unique keys.

use serde_json::{Value, json};
use std::path::Path;
use wasn::engine::{Config, Engine};
use wasn::session::{Response, Session, Status};
use wasn::store::{EpisodeStatus, Store};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

fn h(local: &str) -> String {
    format!("http://example.org/home#{local}")
}

fn milk() -> Result<Store> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl");
    let store = Store::in_memory()?;
    store.load_turtle("kb.ttl", &std::fs::read_to_string(path)?)?;
    Ok(store)
}

fn session(store: &Store) -> Result<Session<'_>> {
    let mut tick = 0u32;
    Ok(Session::new(
        Engine::new(
            store,
            Config {
                policy: wasn::engine::Policy::Paper,
                ..Config::default()
            },
        )?,
        true,
    )?
    .with_clock(move || {
        tick += 1;
        format!("2026-01-01T00:00:{:02}Z", tick % 60)
    }))
}

fn send(s: &mut Session<'_>, line: &Value) -> Response {
    s.handle_line(&line.to_string())
}

/// An episode with a goal and one observation, left active.
fn active_episode(store: &Store) -> Result<String> {
    let mut s = session(store)?;
    send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[h("Coffee_1")]}),
    );
    assert_eq!(r.status, Status::Searching, "{:?}", r.error);
    Ok(r.episode.unwrap_or_default())
}

/// Resumes after `damage`: the episode is abandoned with a reason naming
/// `cause`, the first response says so, and a new goal is accepted.
fn check_abandoned_after(damage: &str, cause: &str) -> Result {
    let store = milk()?;
    let episode = active_episode(&store)?;
    store.update(damage)?;
    let mut s = session(&store)?;
    assert!(s.episode().is_none(), "nothing resumed");
    let iri = oxigraph::model::NamedNode::new(&episode)?;
    let summary = store.episode(&iri)?;
    assert_eq!(summary.status, EpisodeStatus::Abandoned);
    let reason = summary.reason.unwrap_or_default();
    assert!(reason.contains(cause), "{reason}");
    assert!(store.active_episodes()?.is_empty());
    // A new goal, on what the KB still knows.
    let first = send(
        &mut s,
        &json!({"op":"goal","target":h("Coffee_1"),"at":h("Node_1")}),
    );
    assert_eq!(first.status, Status::Searching, "{:?}", first.error);
    let notice = first.notice.unwrap_or_default();
    assert!(
        notice.contains(&episode) && notice.contains("abandoned"),
        "{notice}"
    );
    assert!(notice.contains(cause), "{notice}");
    let second = send(&mut s, &json!({"op":"status"}));
    assert_eq!(second.notice, None, "said once");
    Ok(())
}

#[test]
fn an_episode_whose_kb_changed_is_abandoned_and_the_session_goes_on() -> Result {
    check_abandoned_after(
        // The goal itself gone (an unknown recognised object would only be
        // an unmatched input).
        "DELETE WHERE { <http://example.org/home#Milk_1> ?p ?o }",
        "unknown IRI <http://example.org/home#Milk_1>",
    )
}

#[test]
fn an_episode_whose_log_is_damaged_is_abandoned_and_the_session_goes_on() -> Result {
    check_abandoned_after(
        "DELETE { GRAPH ?g { ?e wasn:request ?r } } INSERT { GRAPH ?g { ?e wasn:request \"{oops\" } } \
         WHERE { GRAPH ?g { ?e wasn:sequence 2 ; wasn:request ?r } }",
        "malformed request",
    )
}

#[test]
fn a_replayable_episode_is_resumed_and_the_first_response_says_so() -> Result {
    let store = milk()?;
    let episode = active_episode(&store)?;
    let mut s = session(&store)?;
    let r = send(&mut s, &json!({"op":"status"}));
    assert_eq!(r.status, Status::Searching);
    assert!(
        r.notice
            .unwrap_or_default()
            .starts_with(&format!("resumed episode <{episode}>"))
    );
    let state = r.session.ok_or("a status response has the session")?;
    assert!(state.active);
    assert_eq!(state.goal.as_deref(), Some(h("Milk_1").as_str()));
    assert_eq!(state.last_request.map(|l| l.op).as_deref(), Some("observe"));
    Ok(())
}

#[test]
fn a_retried_outcome_gets_its_first_response_and_learns_once() -> Result {
    let store = milk()?;
    let mut s = session(&store)?;
    send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1"),"request_id":"g"}),
    );
    let observe = json!({"op":"observe","at":h("Node_2"),"objects":[h("Milk_1")],"request_id":"o"});
    let first = send(&mut s, &observe);
    assert_eq!(first.status, Status::GoalReached);
    assert_eq!(send(&mut s, &observe), first, "not observed twice");
    let outcome = json!({"op":"outcome","success":true,"request_id":"7"});
    let done = send(&mut s, &outcome);
    assert_eq!(done.status, Status::Finished, "{:?}", done.error);
    assert_eq!(done.request_id.as_deref(), Some("7"));
    let after = store.canonical_dump()?;
    let retried = send(&mut s, &outcome);
    assert_eq!(retried, done, "the same response");
    assert_eq!(store.canonical_dump()?, after, "learned once");
    let without_id = send(&mut s, &json!({"op":"outcome","success":true}));
    assert!(
        without_id
            .error
            .unwrap_or_default()
            .contains("no active episode")
    );
    let reused = send(
        &mut s,
        &json!({"op":"outcome","success":false,"request_id":"7"}),
    );
    assert!(reused.error.unwrap_or_default().contains("already used"));
    let status = send(&mut s, &json!({"op":"status"}));
    assert_eq!(status.status, Status::Idle);
    let last = status
        .session
        .and_then(|s| s.last_request)
        .ok_or("a last request")?;
    assert_eq!(
        (last.op.as_str(), last.request_id.as_deref()),
        ("outcome", Some("7"))
    );
    Ok(())
}

#[test]
fn a_request_id_must_be_a_string_and_is_echoed_on_errors() -> Result {
    let store = milk()?;
    let mut s = session(&store)?;
    let r = send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"request_id":3}),
    );
    assert!(
        r.error
            .unwrap_or_default()
            .contains("request_id must be a string")
    );
    let r = send(&mut s, &json!({"op":"observe","request_id":"x"}));
    assert_eq!(r.request_id.as_deref(), Some("x"));
    assert!(r.error.unwrap_or_default().contains("no active episode"));
    Ok(())
}

/// Every step response once had the key `status` twice.
#[test]
fn a_step_response_has_each_key_once() -> Result {
    let store = milk()?;
    let mut s = session(&store)?;
    let r = send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    let text = serde_json::to_string(&r)?;
    assert_eq!(text.matches("\"status\":").count(), 1, "{text}");
    let value: Value = serde_json::from_str(&text)?;
    assert!(value["recommendation"].is_object() && value["explanation"].is_object());
    Ok(())
}
