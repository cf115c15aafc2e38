//! The improved intrinsic tau-G guidance strategy: exact arrival position, velocity and time.
//!
//! Pure functions of their inputs: no I/O, no clock. See `MATH.md` sections 1
//! to 3 (in the project's shared design notes) for every formula; this crate
//! implements the normalized guide `u(s) = 1 + ρ s - (1 + ρ) s²`, in which the
//! paper's singularity ρ = -1 needs no special path.
//!
//! ```
//! use taug::{Trajectory, TrajectoryParams};
//! let traj = Trajectory::new(TrajectoryParams {
//!     t_start: 0.0,
//!     duration: 10.0,
//!     p0: [0.0, 0.0, -20.0],
//!     v0: [-0.4, 0.0, 0.0],
//!     p_goal: [5.0, 3.0, -20.0],
//!     v_goal: [0.1, 0.0, 0.0],
//!     k: [0.3, 0.3, 0.3],
//! })
//! .unwrap();
//! let end = traj.state(10.0);
//! assert_eq!(end.p.x, 5.0);
//! assert_eq!(end.v.x, 0.1);
//! ```

mod axis;
mod classic;
mod error;
mod trajectory;

pub use axis::{Axis, AxisJet, AxisState, Extrema, Extremum};
pub use classic::{TauD, TauDError};
pub use error::{AxisError, AxisName, TrajectoryError};
pub use trajectory::{Peak, SpeedPeak, State, Trajectory, TrajectoryParams, sample_times};
