//! The tau-D strategy, kept for comparison tests: the improved tau-G generalises what it cannot do.

use thiserror::Error;

/// Why tau-D cannot close a gap.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TauDError {
    #[error("tau-D needs a closing gap (tau0 = chi0/chi_dot0 < 0), got tau0 = {0}")]
    NotClosing(f64),
    #[error("coupling k = {0} must lie in (0, 1)")]
    Coupling(f64),
}

/// Tau-D: τ̇ = k constant from the initial time-to-contact τ0 = χ0 / χ̇0.
///
/// Returns the gap and its two derivatives at time t, and the implied arrival
/// time T = -τ0 / k (which the user cannot choose: the reason tau-G exists).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TauD {
    chi0: f64,
    tau0: f64,
    k: f64,
}

impl TauD {
    pub fn new(chi0: f64, chi_dot0: f64, k: f64) -> Result<Self, TauDError> {
        if !(k > 0.0 && k < 1.0) {
            return Err(TauDError::Coupling(k));
        }
        let tau0 = chi0 / chi_dot0;
        if tau0.is_nan() || tau0 >= 0.0 {
            return Err(TauDError::NotClosing(tau0));
        }
        Ok(TauD { chi0, tau0, k })
    }

    /// The arrival time the strategy imposes.
    pub fn arrival_time(&self) -> f64 {
        -self.tau0 / self.k
    }

    /// (χ, χ̇, χ̈) at time t ≥ 0; zero after the arrival time.
    pub fn gap(&self, t: f64) -> (f64, f64, f64) {
        let q = 1.0 + self.k * t / self.tau0;
        if q <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let e = 1.0 / self.k;
        let c = self.chi0 / self.tau0;
        (self.chi0 * q.powf(e), c * q.powf(e - 1.0), c * (1.0 - self.k) / self.tau0 * q.powf(e - 2.0))
    }
}
