//! Engine settings: every knob of the three phases, with the paper's values
//! as defaults where it gives them. Reasons are in `docs/algorithm.md`.

use crate::algo::activation::{Params, ParamsError};

/// How the engine turns activation into a recommendation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// The paper's method as published: the two winner-take-alls decide,
    /// whatever the robot can do where it stands; a sighting of the goal
    /// ends the episode; eq. (12) on every edge the episode touched.
    Paper,
    /// What a robot can carry out (`docs/algorithm.md`): only actions whose
    /// preconditions hold (a look needs its target in view, else the goto
    /// that brings it into view); places searched without the goal are not
    /// revisited; travel goes straight to where the wASN places the goal; a
    /// sighting of the goal the wASN does not predict is verified before it
    /// is declared; eq. (12) on the goal's links and on the links of what
    /// was seen, that pointed right or wrong.
    #[default]
    Robot,
}

/// Where a robot-policy `goto` leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Travel {
    /// To the place the search wants to look from: where the wASN places
    /// the goal, else the deliberation chain's last place; the robot's
    /// navigation plans the way (`docs/algorithm.md`, "Direct travel").
    #[default]
    Direct,
    /// To the next subgoal of the chain, as the paper's recursion does.
    Subgoal,
}

/// What the robot policy does once the wASN's leads are spent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Search {
    /// Search the places not searched yet, by belief per travel, until one
    /// shows the goal or none is left (`docs/algorithm.md`, "Coverage").
    #[default]
    Coverage,
    /// Stop: the episode gives up when no lead is left, or the best is
    /// below `give_up_below` of the first (an owner's explicit stop rule).
    Leads,
}

/// What the initial deliberation spreads over (Section IV.A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    /// The region around the goal and the inputs that the spreads and the
    /// chain depend on, read ring by ring: the same subgoals as `whole`,
    /// without a scan of the store (`docs/algorithm.md`, "Bounded
    /// deliberation").
    #[default]
    Bounded,
    /// A snapshot of the whole wASN, built once per engine.
    Whole,
}

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The recommendation policy: the paper's, or the robot's (default).
    pub policy: Policy,
    /// Where the robot policy's gotos lead (the paper's policy always goes
    /// subgoal by subgoal).
    pub travel: Travel,
    /// Waves and decay in the BoP (eq. 9).
    pub activation: Params,
    /// Waves and decay over the whole wASN in the initial deliberation.
    pub deliberation: Params,
    /// Whether the deliberation reads a bounded region or the whole wASN.
    pub deliberation_scope: Scope,
    /// Whether the initial deliberation looks for subgoals (0 turns it
    /// off; any other value keeps the chain through the best meeting node).
    pub subgoals: usize,
    /// Growth steps before an unmatched input gets a dummy (the paper: 3).
    pub growth_limit: usize,
    /// Recommendations before the episode gives up.
    pub iteration_limit: usize,
    /// Robot policy: what the search does once the wASN's leads are spent.
    pub search: Search,
    /// Robot policy: a lead whose COS activation (eq. 10) is below this
    /// fraction of the episode's first is spent (0: never); then the
    /// coverage search takes over, or with `"search": "leads"` the episode
    /// gives up.
    pub give_up_below: f64,
    /// Robot policy: search looks at one place before the place counts as
    /// searched (0: no limit).
    pub looks_per_place: usize,
    /// SIM (eq. 7) a feature set needs to match a model.
    pub match_threshold: f64,
    /// A detection's evidence (its class score times SIM) at which it
    /// counts as the recogniser naming the individual; below it, a
    /// detection of the goal is checked before the goal is declared
    /// (`docs/algorithm.md`, "Detections").
    pub detection_accept: f64,
    /// η of eq. (12).
    pub learning_rate: f64,
    /// Dummy nodes for inputs that match nothing (this paper). Off, an
    /// unmatched individual is taken at face value and copied into the BoP,
    /// and an unmatched feature set is dropped: the authors' 2008 method.
    pub dummies: bool,
    /// On a server a fleet shares: each cycle asks whether another robot
    /// learnt since, and if so reads the BoP's weights again (one request
    /// a cycle; off, what others learnt arrives at the next goal).
    pub share_every_cycle: bool,
    /// Answer first: a request's write into the episode graph and the
    /// sharing check wait for [`crate::engine::Engine::flush`] and
    /// [`crate::engine::Engine::read_ahead`], which a robot's driver
    /// calls while the robot acts. On a server they are most of a quiet
    /// cycle's time. A crash between an answer and its write loses that
    /// request from the log (`docs/algorithm.md`, "Answer first").
    pub answer_first: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            policy: Policy::default(),
            travel: Travel::default(),
            activation: Params::default(),
            deliberation: Params {
                waves: 6,
                decay: 0.7,
            },
            deliberation_scope: Scope::default(),
            subgoals: 1,
            growth_limit: 3,
            iteration_limit: 30,
            search: Search::default(),
            give_up_below: 0.02,
            looks_per_place: 4,
            match_threshold: 0.75,
            detection_accept: 0.5,
            learning_rate: 0.1,
            dummies: true,
            share_every_cycle: true,
            answer_first: false,
        }
    }
}

/// A configuration value out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A parameter outside its interval.
    #[error("invalid configuration: {name} {value} not in {range}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The interval it must lie in.
        range: &'static str,
    },
    /// No recommendation allowed at all.
    #[error("invalid configuration: iteration_limit must be at least 1")]
    NoIterations,
    /// Bad activation parameters.
    #[error("invalid configuration: {0}")]
    Activation(#[from] ParamsError),
}

impl Config {
    /// Checks every parameter's range.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first bad parameter.
    pub fn validate(self) -> Result<Self, ConfigError> {
        self.activation.validate()?;
        self.deliberation.validate()?;
        let unit = |name, value: f64| {
            if value > 0.0 && value <= 1.0 {
                Ok(())
            } else {
                Err(ConfigError::OutOfRange {
                    name,
                    value,
                    range: "(0,1]",
                })
            }
        };
        unit("match_threshold", self.match_threshold)?;
        unit("learning_rate", self.learning_rate)?;
        unit("detection_accept", self.detection_accept)?;
        if self.iteration_limit == 0 {
            return Err(ConfigError::NoIterations);
        }
        if !(0.0..1.0).contains(&self.give_up_below) {
            return Err(ConfigError::OutOfRange {
                name: "give_up_below",
                value: self.give_up_below,
                range: "[0,1)",
            });
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(Config::default().validate(), Ok(Config::default()));
        let bad = Config {
            learning_rate: 0.0,
            ..Config::default()
        };
        let e = bad.validate().unwrap_err();
        assert!(
            e.to_string().contains("learning_rate 0 not in (0,1]"),
            "{e}"
        );
        let bad = Config {
            match_threshold: f64::NAN,
            ..Config::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(ConfigError::OutOfRange {
                name: "match_threshold",
                ..
            })
        ));
        let bad = Config {
            iteration_limit: 0,
            ..Config::default()
        };
        assert_eq!(bad.validate(), Err(ConfigError::NoIterations));
    }
}
