//! What a session remembers of the requests it applied: the last one (for
//! `status`) and the last responses by `request_id`, so a request retried
//! after its reply was lost is answered again, not applied twice.
//!
//! Architecture invariant: bounded, in memory only; at most
//! [`REMEMBERED`] responses are kept, the oldest forgotten first.

use super::{Request, Response, SessionError};
use crate::engine::Episode;
use std::collections::VecDeque;

/// How many responses are kept by `request_id`.
pub const REMEMBERED: usize = 64;

/// The last applied request, as `status` reports it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
pub struct LastRequest {
    /// Its `op`.
    pub op: String,
    /// Its `request_id`, when it had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub request_id: Option<String>,
    /// When it was applied (`xsd:dateTime`).
    pub time: String,
}

/// The answer to `{"op":"status"}`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
pub struct SessionState {
    /// Whether an episode is being pursued.
    pub active: bool,
    /// The episode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode: Option<String>,
    /// Its goal target.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
    /// Its goal action.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_action: Option<String>,
    /// The last request this session applied (a replayed one after a
    /// resume), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_request: Option<LastRequest>,
}

#[derive(Default)]
pub(super) struct Memory {
    last: Option<LastRequest>,
    answered: VecDeque<(String, Request, Response)>,
}

impl Memory {
    /// The response already given under `id`, if `request` is the same
    /// request.
    ///
    /// # Errors
    /// [`SessionError::RequestIdReused`] when `id` answered another request.
    pub(super) fn recall(
        &self,
        id: &str,
        request: &Request,
    ) -> Result<Option<Response>, SessionError> {
        match self.answered.iter().find(|(i, _, _)| i == id) {
            Some((_, r, response)) if r == request => Ok(Some(response.clone())),
            Some(_) => Err(SessionError::RequestIdReused(id.to_owned())),
            None => Ok(None),
        }
    }

    /// Notes a request replayed from the episode's log (its id is not
    /// logged, and its response was given by an earlier process).
    pub(super) fn replayed(&mut self, request: &Request, time: &str) {
        self.last = Some(LastRequest {
            op: request.op().to_owned(),
            request_id: None,
            time: time.to_owned(),
        });
    }

    /// Notes an applied request and, under its id, its response.
    pub(super) fn applied(
        &mut self,
        request: &Request,
        id: Option<&str>,
        time: &str,
        response: &Response,
    ) {
        self.replayed(request, time);
        if let Some(last) = self.last.as_mut() {
            last.request_id = id.map(str::to_owned);
        }
        if let Some(id) = id {
            if self.answered.len() == REMEMBERED {
                self.answered.pop_front();
            }
            let mut kept = response.clone();
            kept.notice = None;
            self.answered
                .push_back((id.to_owned(), request.clone(), kept));
        }
    }

    pub(super) fn state(&self, episode: Option<&Episode>) -> SessionState {
        SessionState {
            active: episode.is_some(),
            episode: episode.map(|e| e.iri.as_str().to_owned()),
            goal: episode.map(|e| e.goal.as_str().to_owned()),
            goal_action: episode.map(|e| e.goal_action.as_str().to_owned()),
            last_request: self.last.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::Status;

    fn outcome(success: bool) -> Request {
        Request::Outcome { success }
    }

    #[test]
    fn a_response_is_recalled_for_the_same_request_only() {
        let mut m = Memory::default();
        let answer = Response::new(Status::Finished);
        m.applied(&outcome(true), Some("a"), "t", &answer);
        assert!(matches!(m.recall("a", &outcome(true)), Ok(Some(r)) if r == answer));
        assert!(matches!(
            m.recall("a", &outcome(false)),
            Err(SessionError::RequestIdReused(_))
        ));
        assert!(matches!(m.recall("b", &outcome(true)), Ok(None)));
        assert_eq!(
            m.state(None).last_request.map(|l| l.op),
            Some("outcome".into())
        );
    }

    #[test]
    fn only_the_last_responses_are_kept() {
        let mut m = Memory::default();
        for i in 0..=REMEMBERED {
            m.applied(
                &outcome(true),
                Some(&i.to_string()),
                "t",
                &Response::new(Status::Finished),
            );
        }
        assert_eq!(m.answered.len(), REMEMBERED);
        assert!(
            matches!(m.recall("0", &outcome(true)), Ok(None)),
            "the oldest is forgotten"
        );
        assert!(matches!(m.recall("1", &outcome(true)), Ok(Some(_))));
    }
}
