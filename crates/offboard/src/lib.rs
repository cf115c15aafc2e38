//! PX4 offboard control over MAVLink as values, both sides, with no I/O: the companion computer's
//! (`Offboard`: what an agent sends its autopilot) and a PX4-like vehicle's (`Px4`: what
//! world-sim's simulated vehicles answer). Each takes the time and the messages received as
//! arguments and returns the messages to send, so the programs own the sockets and the clocks.
//!
//! The conventions are PX4's (v1.14 on): heartbeats at 1 Hz, a setpoint stream before the switch
//! to OFFBOARD, mode and arming by acknowledged `COMMAND_LONG`s, `SET_POSITION_TARGET_LOCAL_NED`
//! in `MAV_FRAME_LOCAL_NED` with position, velocity and acceleration, the state in
//! `LOCAL_POSITION_NED`. A vehicle's local frame is the mission's NED frame shifted by its home:
//! mission = local + home.

mod companion;
mod messages;
mod vehicle;

pub use companion::{Config, Event, Failsafe, Offboard, Phase, Why};
pub use mavlink::MavHeader;
pub use mavlink::dialects::common::MavMessage;
pub use messages::{
    COMPANION_COMPONENT, FEED_FORWARD_MASK, Measured, PX4_OFFBOARD, Setpoint, custom_mode_main, setpoint_of,
};
pub use vehicle::{Px4, Px4Config, Px4Event, Target};

use thiserror::Error;

/// A setting of either side that cannot work.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SettingError {
    #[error("--setpoint-rate {0}: PX4 needs a setpoint stream of more than 2 Hz; give 20 to 1000 Hz")]
    SetpointRate(f64),
    #[error("{name} {value}: must be a positive number of seconds")]
    Seconds { name: &'static str, value: f64 },
    #[error("the home offset {0:?} is not a finite position")]
    Home([f64; 3]),
}
