//! One UAV's onboard planner, whichever it is: what the UAV senses goes in, one step, the outcome comes out.
//!
//! This is all an agent on a UAV's computer needs besides the protocol: the in-process runner
//! (`world`) and the `agent` program both call [`Brain::step`] with the same inputs, which is why
//! they agree. No I/O, no clock: the program passes a [`Clock`] for solve times.

mod brain;
mod clock;
mod outcome;
mod sensed;
pub mod setup;

pub use brain::Brain;
pub use clock::{Clock, NoClock};
pub use outcome::{Broadcast, Fly, Inbound, Messages, Outcome, Rejected, Shared, Solve, SolveSample};
pub use sensed::Sensed;
pub use setup::dmpc_config;
