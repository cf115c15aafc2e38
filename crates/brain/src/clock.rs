//! Time as an argument: libraries read no clocks, the programs pass one in.

/// Time supplied by the program, in seconds since an origin of its choice.
/// `Sync`: the in-process runner steps several planners at once against one clock.
pub trait Clock: Sync {
    /// Wall-clock time (how long a run took).
    fn now(&self) -> f64;

    /// CPU time of the calling thread (what a planner's step cost, whatever else shares the
    /// machine); the wall clock where the program has no better.
    fn cpu(&self) -> f64 {
        self.now()
    }
}

/// A clock that never moves: for runs whose results must not depend on timings (tests, parity).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl Clock for NoClock {
    fn now(&self) -> f64 {
        0.0
    }
}
