//! `launcher track`: flies Corke's quadrotor along one tau-G trajectory and reports how well it followed.

use clap::Args;
use vehicle::{Gains, QuadParams, QuadState, Reference, TrackReport, track};

use crate::Failure;
use crate::args::parse_finite;
use crate::trajectory::TrajectorySpec;

#[derive(Debug, Args)]
pub struct TrackArgs {
    #[command(flatten)]
    pub spec: TrajectorySpec,
    /// Physics (and control) step, s.
    #[arg(long, value_name = "SECONDS", default_value_t = 1e-3, value_parser = parse_finite, allow_hyphen_values = true)]
    pub physics_step: f64,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &TrackArgs) -> Result<(), Failure> {
    if !(args.physics_step > 0.0 && args.physics_step <= 0.05) {
        return Err(Failure::Usage(format!("--physics-step: must lie in (0, 0.05] s, got {}", args.physics_step)));
    }
    let traj = args.spec.build()?;
    for (axis, k) in ["x", "y", "z"].iter().zip(args.spec.k) {
        if k >= 0.5 {
            return Err(Failure::Usage(format!(
                "--k: k{axis} = {k} is not flyable: for k >= 0.5 the acceleration does not return to zero at T (use k in (0, 0.5))"
            )));
        }
    }
    let params = QuadParams::corke();
    let start = traj.state(traj.t_start());
    // The vehicle starts in the trajectory's initial state, attitude included (trimmed for a(0)).
    let initial = QuadState::trimmed(start.p, start.v, start.a, 0.0, params.g);
    let reference = |t: f64| {
        let s = traj.state(t);
        Reference { p: s.p, v: s.v, a: s.a, yaw: 0.0 }
    };
    let report = track(params, Gains::default(), initial, reference, traj.t_start(), traj.t_end(), args.physics_step)
        .map_err(|e| Failure::Other(anyhow::anyhow!("flying the trajectory failed: {e}")))?;
    if args.json {
        let text = serde_json::to_string_pretty(&report).map_err(anyhow::Error::from)?;
        crate::emit(&format!("{text}\n"))
    } else {
        crate::emit(&table(&report))
    }
}

fn table(r: &TrackReport) -> String {
    let mut o = String::new();
    let rows = [
        ("RMS position error", r.rms_position_error_m, "m"),
        ("max position error", r.max_position_error_m, "m"),
        ("arrival position error", r.arrival_position_error_m, "m"),
        ("arrival velocity error", r.arrival_velocity_error_mps, "m/s"),
        ("max velocity error", r.max_velocity_error_mps, "m/s"),
        ("max rotor speed", r.max_rotor_speed_rad_s, "rad/s"),
        ("min rotor speed", r.min_rotor_speed_rad_s, "rad/s"),
        ("rotor saturated", r.rotor_saturated_fraction * 100.0, "% of steps"),
        ("max tilt", r.max_tilt_deg, "deg"),
    ];
    for (name, value, unit) in rows {
        say!(o, "{name:<24} {value:>12.6} {unit}");
    }
    say!(o, "{:<24} {:>12} ({} s each)", "steps", r.steps, r.physics_step_s);
    o
}
