//! The procedure's phases.

use serde::{Deserialize, Serialize};

/// The procedure's phases, in order. The log stores them as their number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// 0: hands to the pre-grasp poses.
    Approach = 0,
    /// 1: hands closing in until tactile contact.
    Search = 1,
    /// 2: the master steps toward the goal, the slave follows.
    Transfer = 2,
    /// 3: holding at the goal while the box settles.
    Place = 3,
    /// 4: grips open, hands back away.
    Release = 4,
    /// 5: finished.
    Done = 5,
}

impl Phase {
    /// All phases, in order.
    pub const ALL: [Phase; 6] = [
        Phase::Approach,
        Phase::Search,
        Phase::Transfer,
        Phase::Place,
        Phase::Release,
        Phase::Done,
    ];

    /// Lower-case name, as in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Approach => "approach",
            Phase::Search => "search",
            Phase::Transfer => "transfer",
            Phase::Place => "place",
            Phase::Release => "release",
            Phase::Done => "done",
        }
    }
}
