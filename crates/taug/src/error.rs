//! Error values of the tau-G library: every invalid input is a value, never a panic or a NaN.

use std::fmt;

/// One of the three axes of a 4D trajectory (NED frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum AxisName {
    X,
    Y,
    Z,
}

impl AxisName {
    pub const ALL: [AxisName; 3] = [AxisName::X, AxisName::Y, AxisName::Z];

    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for AxisName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AxisName::X => "x",
            AxisName::Y => "y",
            AxisName::Z => "z",
        })
    }
}

/// Why one axis cannot be guided.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AxisError {
    #[error("duration T = {0} must be positive and finite")]
    Duration(f64),
    #[error("coupling k = {0} must lie in the open interval (0, 1)")]
    Coupling(f64),
    #[error("{name} = {value} is not finite")]
    NotFinite { name: &'static str, value: f64 },
    /// ρ < -2: the guide reaches zero before T, so the gap would close early and reopen.
    #[error("invalid with k = {k}: rho = k*dv0*T/chi0 = {rho} is below the bound -2 (this axis needs k <= {k_max})")]
    Invalid { k: f64, rho: f64, k_max: f64 },
    /// χ0 ≈ 0 with Δv0 ≠ 0: ρ diverges and so would the velocity.
    #[error(
        "degenerate: the position gap chi0 = xT - x0 - vT*T = {chi0} is zero but the velocity gap vT - v0 = {dv0} is not; tau-G cannot guide this axis"
    )]
    Degenerate { chi0: f64, dv0: f64 },
}

/// Why a 3D trajectory cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("start time t_start = {0} is not finite")]
    StartTime(f64),
    #[error("axis {axis}: {source}")]
    Axis {
        axis: AxisName,
        #[source]
        source: AxisError,
    },
}
