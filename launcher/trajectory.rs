//! `launcher trajectory`: samples one improved tau-G trajectory as CSV or JSON.

use std::io::{BufWriter, Write};

use clap::{Args, ValueEnum};
use serde_json::{Map, Value, json};
use taug::{AxisError, AxisName, State, Trajectory, TrajectoryError, TrajectoryParams};

use crate::Failure;
use crate::args::{parse_finite, parse_vec3};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Csv,
    Json,
}

/// The one trajectory, as a user states it.
#[derive(Debug, Clone, Args)]
pub struct TrajectorySpec {
    /// Start position, m (NED: x north, y east, z down).
    #[arg(long = "p0", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub p0: [f64; 3],
    /// Start velocity, m/s.
    #[arg(long = "v0", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub v0: [f64; 3],
    /// Goal position, reached exactly at T.
    #[arg(long = "pT", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub p_goal: [f64; 3],
    /// Goal velocity, reached exactly at T.
    #[arg(long = "vT", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub v_goal: [f64; 3],
    /// Duration of the movement, s (> 0).
    #[arg(long = "T", value_name = "SECONDS", value_parser = parse_finite, allow_hyphen_values = true)]
    pub duration: f64,
    /// Coupling coefficients per axis, each in (0, 1); only (0, 0.5) ends with zero acceleration.
    #[arg(long = "k", value_name = "KX,KY,KZ", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub k: [f64; 3],
}

impl TrajectorySpec {
    /// Builds the trajectory (starting at t = 0), or the one-line reason naming the argument.
    pub fn build(&self) -> Result<Trajectory, Failure> {
        let params = TrajectoryParams {
            t_start: 0.0,
            duration: self.duration,
            p0: self.p0,
            v0: self.v0,
            p_goal: self.p_goal,
            v_goal: self.v_goal,
            k: self.k,
        };
        Trajectory::new(params).map_err(|e| Failure::Usage(explain(&e, self.duration)))
    }
}

/// One line that names the argument at fault and why.
fn explain(e: &TrajectoryError, duration: f64) -> String {
    match *e {
        TrajectoryError::StartTime(t) => format!("start time {t} is not finite"),
        TrajectoryError::Axis { axis, source } => match source {
            AxisError::Duration(_) => format!("--T: the duration must be positive, got {duration}"),
            AxisError::Coupling(k) => format!("--k: k{axis} = {k} is outside (0, 1)"),
            AxisError::NotFinite { name, value } => format!("axis {axis}: {name} = {value} is not finite"),
            AxisError::Invalid { k, rho, k_max } => format!(
                "--k: axis {axis} is not valid with k{axis} = {k}: rho = k*dv0*T/chi0 = {rho} is below the bound -2 (k{axis} <= {k_max} would be valid)"
            ),
            AxisError::Degenerate { chi0, dv0 } => format!(
                "--pT/--vT: axis {axis} is degenerate: chi0 = pT - p0 - vT*T = {chi0} is zero while vT - v0 = {dv0} is not, so tau-G cannot guide it (change --pT, --vT or --T)"
            ),
        },
    }
}

#[derive(Debug, Args)]
pub struct TrajectoryArgs {
    #[command(flatten)]
    pub spec: TrajectorySpec,
    /// Sampling step, s; samples at 0, dt, 2dt, ... and always at T.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.1, value_parser = parse_finite, allow_hyphen_values = true)]
    pub dt: f64,
    /// Output format: CSV with header t,x,y,z,vx,vy,vz,ax,ay,az, or a JSON array of objects with those keys.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// The same as --format json (as every command that prints JSON spells it).
    #[arg(long, conflicts_with = "format")]
    pub json: bool,
    /// Also report the velocity extrema per axis and the maximum speed.
    #[arg(long)]
    pub summary: bool,
}

const COLUMNS: [&str; 10] = ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"];

fn row(t: f64, s: &State) -> [f64; 10] {
    [t, s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z, s.a.x, s.a.y, s.a.z]
}

pub fn run(args: &TrajectoryArgs) -> Result<(), Failure> {
    if args.dt <= 0.0 {
        return Err(Failure::Usage(format!("--dt: the step must be positive, got {}", args.dt)));
    }
    let traj = args.spec.build()?;
    let samples = (traj.duration() / args.dt).ceil();
    if samples > 1e8 {
        return Err(Failure::Usage(format!(
            "--dt: {} s gives {samples} samples over T = {} s; use a larger step",
            args.dt,
            traj.duration()
        )));
    }
    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    match if args.json { Format::Json } else { args.format } {
        Format::Csv => {
            writeln!(out, "{}", COLUMNS.join(","))?;
            for (t, s) in traj.sample(args.dt) {
                let cells: Vec<String> = row(t, &s).iter().map(|v| v.to_string()).collect();
                writeln!(out, "{}", cells.join(","))?;
            }
            if args.summary {
                for line in summary_lines(&traj) {
                    writeln!(out, "# {line}")?;
                }
            }
        }
        Format::Json => {
            let samples: Vec<Value> = traj
                .sample(args.dt)
                .map(|(t, s)| {
                    let obj: Map<String, Value> =
                        COLUMNS.iter().zip(row(t, &s)).map(|(k, v)| (k.to_string(), json!(v))).collect();
                    Value::Object(obj)
                })
                .collect();
            let doc = if args.summary {
                json!({ "samples": samples, "summary": summary_json(&traj) })
            } else {
                Value::Array(samples)
            };
            serde_json::to_writer_pretty(&mut out, &doc).map_err(std::io::Error::from)?;
            writeln!(out)?;
        }
    }
    out.flush()?;
    Ok(())
}

/// The summary as JSON: per axis ρ, extrema and max |v|; the 3D peak speed.
pub fn summary_json(traj: &Trajectory) -> Value {
    let axes: Map<String, Value> = AxisName::ALL
        .iter()
        .map(|&name| {
            let a = traj.axis(name);
            let peak = a.max_abs_velocity();
            let extrema: Vec<Value> = a.velocity_extrema().iter().map(|e| json!({ "t": e.t, "v": e.v })).collect();
            let v = json!({
                "rho": a.rho(),
                "chi0": a.chi0(),
                "uniform": a.is_uniform(),
                "velocity_extrema": extrema,
                "max_abs_velocity": { "t": peak.t, "v": peak.v },
            });
            (name.to_string(), v)
        })
        .collect();
    let peak = traj.max_speed();
    json!({
        "axes": axes,
        "max_speed": { "t": peak.t, "speed": peak.speed },
        "speed_bound": traj.speed_bound(),
    })
}

fn summary_lines(traj: &Trajectory) -> Vec<String> {
    let mut lines = vec!["summary".to_string()];
    for name in AxisName::ALL {
        let a = traj.axis(name);
        let extrema: Vec<String> = a.velocity_extrema().iter().map(|e| format!("v={} at t={}", e.v, e.t)).collect();
        let peak = a.max_abs_velocity();
        lines.push(format!(
            "axis {name}: rho={} chi0={}{} extrema=[{}] max_abs_v={} at t={}",
            a.rho(),
            a.chi0(),
            if a.is_uniform() { " (uniform)" } else { "" },
            extrema.join("; "),
            peak.v.abs(),
            peak.t
        ));
    }
    let peak = traj.max_speed();
    lines.push(format!("max_speed={} at t={}", peak.speed, peak.t));
    lines
}
