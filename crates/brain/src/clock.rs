//! Wall-clock time as an argument: libraries read no clocks, the programs pass one in.

/// Wall-clock time supplied by the program, in seconds since an origin of its choice.
pub trait Clock {
    fn now(&self) -> f64;
}

/// A clock that never moves: for runs whose results must not depend on timings (tests, parity).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl Clock for NoClock {
    fn now(&self) -> f64 {
        0.0
    }
}
