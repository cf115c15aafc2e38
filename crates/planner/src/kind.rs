//! Which planner a UAV runs: the name results carry and reports print.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Which planner the UAVs run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PlannerKind {
    /// Improved tau-G with DRHO (this project's method).
    #[serde(rename = "taug-drho")]
    TauG,
    /// The DMPC baseline (MATH.md 7).
    #[serde(rename = "dmpc")]
    Dmpc,
    /// The DMPC baseline tracking a timed reference that meets every arrival time and velocity
    /// (MATH.md 10).
    #[serde(rename = "dmpc-timed")]
    DmpcTimed,
}

impl PlannerKind {
    /// The name in `metrics.json` and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            PlannerKind::TauG => "taug-drho",
            PlannerKind::Dmpc => "dmpc",
            PlannerKind::DmpcTimed => "dmpc-timed",
        }
    }

    /// How figures and reports name it.
    pub fn label(self) -> &'static str {
        match self {
            PlannerKind::TauG => "tau-G DRHO",
            PlannerKind::Dmpc => "DMPC",
            PlannerKind::DmpcTimed => "timed DMPC",
        }
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}
