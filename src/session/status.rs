//! The state a response reports, as the protocol names it.

/// The state a response reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The episode goes on: do the recommendation.
    Searching,
    /// The goal was perceived: send the outcome.
    GoalReached,
    /// The engine gave up: send the outcome.
    GaveUp,
    /// The outcome was recorded; the episode is over.
    Finished,
    /// The request was refused; nothing changed.
    Error,
    /// No episode is active (the answer to `status`).
    Idle,
}

impl From<crate::engine::Status> for Status {
    fn from(s: crate::engine::Status) -> Self {
        match s {
            crate::engine::Status::Searching => Self::Searching,
            crate::engine::Status::GoalReached => Self::GoalReached,
            crate::engine::Status::GaveUp => Self::GaveUp,
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Searching => "searching",
            Self::GoalReached => "goal_reached",
            Self::GaveUp => "gave_up",
            Self::Finished => "finished",
            Self::Error => "error",
            Self::Idle => "idle",
        })
    }
}
