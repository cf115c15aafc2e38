//! The checks a config must pass, each failing with the field, the value and the reason.

use glam::DVec3;

use crate::building::Building;
use crate::config::{MissionConfig, TaskSpec};
use crate::error::{FieldPath, Invalid, invalid};
use crate::formation::Formations;
use crate::intruder::{Bounds, Intruder, Motion, TimedPoint, random_walk};
use crate::path::Path;
use crate::task::{Target, Task, Uav, task_times};

fn positive(at: FieldPath, value: f64) -> Result<(), Invalid> {
    if value > 0.0 && value.is_finite() { Ok(()) } else { Err(invalid(at, format!("{value}: must be positive"))) }
}

fn finite3(at: FieldPath, v: [f64; 3]) -> Result<DVec3, Invalid> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(DVec3::from_array(v))
    } else {
        Err(invalid(at, format!("{v:?}: must be finite numbers")))
    }
}

pub(crate) fn params(c: &MissionConfig) -> Result<(), Invalid> {
    let root = FieldPath::root();
    let p = &c.params;
    let at = root.key("params");
    for (name, v) in [
        ("r_safe", p.r_safe),
        ("r_collision", p.r_collision),
        ("r_comm", p.r_comm),
        ("r_view", p.r_view),
        ("v_max", p.v_max),
        ("a_max", p.a_max),
        ("ts", p.ts),
    ] {
        positive(at.key(name), v)?;
    }
    if p.v_max > crate::feasibility::TRACKED_SPEED {
        return Err(invalid(
            at.key("v_max"),
            format!(
                "{} m/s: beyond the {} m/s the vehicle's tracking is tested at (Corke's model has no body drag, so nothing in the simulation would stop it; a real vehicle would)",
                p.v_max,
                crate::feasibility::TRACKED_SPEED
            ),
        ));
    }
    if p.r_collision > p.r_safe {
        return Err(invalid(
            at.key("r_collision"),
            format!("{}: must not exceed r_safe = {}", p.r_collision, p.r_safe),
        ));
    }
    if p.r_comm <= p.r_safe {
        return Err(invalid(at.key("r_comm"), format!("{}: must exceed r_safe = {}", p.r_comm, p.r_safe)));
    }
    if p.r_view <= p.r_safe {
        return Err(invalid(at.key("r_view"), format!("{}: must exceed r_safe = {}", p.r_view, p.r_safe)));
    }
    if let Some(ceiling) = p.ceiling {
        positive(at.key("ceiling"), ceiling)?;
    }
    let pl = &c.planner;
    let at = root.key("planner");
    positive(at.key("tolerance"), pl.tolerance)?;
    if pl.max_iterations == 0 {
        return Err(invalid(at.key("max_iterations"), "0: must be at least 1"));
    }
    if pl.particles < 2 {
        return Err(invalid(at.key("particles"), format!("{}: PSO needs at least 2 particles", pl.particles)));
    }
    if !(pl.k_min > 0.0 && pl.k_min < pl.k_max && pl.k_max < 0.5) {
        let (field, value) = if pl.k_min > 0.0 && pl.k_min < 0.5 { ("k_max", pl.k_max) } else { ("k_min", pl.k_min) };
        return Err(invalid(
            at.key(field),
            format!(
                "{value}: need 0 < k_min < k_max < 0.5 (only k in (0, 0.5) ends with zero acceleration), got [{}, {}]",
                pl.k_min, pl.k_max
            ),
        ));
    }
    for (name, v) in [
        ("look_ahead", pl.look_ahead),
        ("sample_dt", pl.sample_dt),
        ("tracking_error_bound", pl.tracking_error_bound),
        ("target_horizon", pl.target_horizon),
        ("stuck_after", pl.stuck_after),
    ] {
        positive(at.key(name), v)?;
    }
    for (name, v) in
        [("body_growth", pl.body_growth), ("body_horizon", pl.body_horizon), ("body_memory", pl.body_memory)]
    {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(invalid(at.key(name), format!("{v}: must be zero or positive")));
        }
    }
    if !(pl.separation_margin >= 0.0 && pl.separation_margin <= p.r_safe) {
        return Err(invalid(
            at.key("separation_margin"),
            format!("{}: must lie in [0, r_safe = {}] m", pl.separation_margin, p.r_safe),
        ));
    }
    if let Some(d) = pl.delay_bound {
        let simulated = c.comm.delay + c.comm.jitter;
        if !(d.is_finite() && (0.0..=60.0).contains(&d)) {
            return Err(invalid(at.key("delay_bound"), format!("{d}: must lie in [0, 60] s")));
        }
        if d < simulated {
            return Err(invalid(
                at.key("delay_bound"),
                format!(
                    "{d}: below the simulated radio's longest delay ([comm] delay + jitter = {simulated} s): \
                     plans would cross unseen"
                ),
            ));
        }
    }
    if let Some(period) = pl.conflict_period {
        return Err(invalid(
            at.key("conflict_period"),
            format!(
                "{period}: no longer a setting: the conflict alarm runs at every sensing instant, so its period is \
                 1 / physics.sense_rate; remove the line"
            ),
        ));
    }
    let w = &pl.weights;
    for (name, v) in [
        ("length", w.length),
        ("neighbours", w.neighbours),
        ("obstacles", w.obstacles),
        ("limits", w.limits),
        ("steps", w.steps),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(invalid(at.key("weights").key(name), format!("{v}: weights must be zero or positive")));
        }
    }
    let at = root.key("physics");
    if !(c.physics.step > 0.0 && c.physics.step <= 0.01) {
        return Err(invalid(
            at.key("step"),
            format!("{}: must lie in (0, 0.01] s for the quadrotor's dynamics", c.physics.step),
        ));
    }
    positive(at.key("sense_rate"), c.physics.sense_rate)?;
    // The conflict alarm runs at every sensing instant, and a sampling instant is one of them.
    if c.physics.sense_rate * c.params.ts < 1.0 - 1e-9 {
        return Err(invalid(
            at.key("sense_rate"),
            format!(
                "{} Hz: fewer than one sensing instant per sampling period (params.ts = {} s): the conflict \
                 alarm runs and each replan starts at a sensing instant, so it must be at least 1 / ts = {} Hz",
                c.physics.sense_rate,
                c.params.ts,
                1.0 / c.params.ts
            ),
        ));
    }
    disturbance(c)?;
    comm(c)?;
    sensor(c)?;
    c.vehicle.validate().map_err(|e| invalid(root.key("vehicle").key(e.field), format!("{}: {}", e.value, e.why)))?;
    // Plans within a_max are what the controller is asked to fly: more than the vehicle gives
    // and it lags its plan, which the separation budget does not allow for.
    let level = crate::feasibility::level_accel_max(&c.vehicle, c.controller.max_tilt);
    if p.a_max > level + 1e-9 {
        return Err(invalid(
            root.key("params").key("a_max"),
            format!(
                "{} m/s²: more than the vehicle gives in level flight, {:.2} m/s² (thrust-to-weight {:.2} at {} % of full thrust, tilt at most {}°, controller.max_tilt); lower a_max, or give the vehicle more thrust ([vehicle] rotor_max)",
                p.a_max,
                level,
                c.vehicle.thrust_to_weight(),
                100.0 * crate::feasibility::THRUST_HEADROOM,
                c.controller.max_tilt.to_degrees().round()
            ),
        ));
    }
    Ok(())
}

fn sensor(c: &MissionConfig) -> Result<(), Invalid> {
    let s = &c.sensor;
    let at = FieldPath::root().key("sensor");
    if !(1..=3600).contains(&s.rays) {
        return Err(invalid(at.key("rays"), format!("{}: must be 1 to 3600", s.rays)));
    }
    if !(s.fov_deg > 0.0 && s.fov_deg <= 360.0) {
        return Err(invalid(at.key("fov_deg"), format!("{}: must lie in (0, 360] degrees", s.fov_deg)));
    }
    if !(s.miss >= 0.0 && s.miss < 1.0) {
        return Err(invalid(at.key("miss"), format!("{}: must lie in [0, 1), a chance per return", s.miss)));
    }
    Ok(())
}

fn comm(c: &MissionConfig) -> Result<(), Invalid> {
    c.comm.check().map_err(|e| invalid(FieldPath::root().key("comm").key(e.field), e.why))
}

fn disturbance(c: &MissionConfig) -> Result<(), Invalid> {
    let d = &c.disturbance;
    let at = FieldPath::root().key("disturbance");
    let wind = finite3(at.key("wind_mean"), d.wind_mean)?;
    // Beyond what the vehicle can hold against: a config error, not a flight.
    let strongest = 15.0;
    if wind.length() > strongest {
        return Err(invalid(
            at.key("wind_mean"),
            format!(
                "{:?}: {:.1} m/s, more than the {strongest} m/s the quadrotor can fly in",
                d.wind_mean,
                wind.length()
            ),
        ));
    }
    for (name, v) in [
        ("gust_std", d.gust_std),
        ("position_noise_std", d.position_noise_std),
        ("velocity_noise_std", d.velocity_noise_std),
        ("obstacle_noise_std", d.obstacle_noise_std),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(invalid(at.key(name), format!("{v}: must be zero or positive")));
        }
    }
    positive(at.key("gust_time"), d.gust_time)?;
    for (name, v) in [("mass_error", d.mass_error), ("inertia_error", d.inertia_error)] {
        if !(v > -0.5 && v < 0.5) {
            return Err(invalid(at.key(name), format!("{v}: must lie in (-0.5, 0.5), a fraction of the true value")));
        }
    }
    Ok(())
}

/// UAV ids are positive and unique (checked first: formations refer to them).
pub(crate) fn uav_ids(c: &MissionConfig) -> Result<(), Invalid> {
    for (i, spec) in c.uavs.iter().enumerate() {
        let at = FieldPath::root().key("uav").index(i).key("id");
        if spec.id == 0 {
            return Err(invalid(at, "0: UAV ids are positive integers"));
        }
        if c.uavs[..i].iter().any(|u| u.id == spec.id) {
            return Err(invalid(at, format!("{}: a UAV with this id is already defined", spec.id)));
        }
    }
    Ok(())
}

pub(crate) fn buildings(c: &MissionConfig) -> Result<Vec<Building>, Invalid> {
    let mut out: Vec<Building> = Vec::new();
    for (i, spec) in c.buildings.iter().enumerate() {
        let at = FieldPath::root().key("building").index(i);
        if out.iter().any(|b| b.id() == spec.id()) {
            return Err(invalid(
                at.key("id"),
                format!("\"{}\": a building with this id is already defined", spec.id()),
            ));
        }
        if spec.center().iter().any(|x| !x.is_finite()) {
            return Err(invalid(at.key("center"), format!("{:?}: must be finite", spec.center())));
        }
        for (field, v) in spec.positive_fields() {
            let key = field.split('[').next().unwrap_or(field);
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(at.key(key), format!("{field} = {v}: must be positive")));
            }
        }
        out.push(Building::new(spec.clone()));
    }
    Ok(out)
}

/// A point must be in the air and at least r_safe from every building.
fn check_clear(at: FieldPath, what: &str, p: DVec3, buildings: &[Building], r_safe: f64) -> Result<(), Invalid> {
    if p.z > -r_safe {
        return Err(invalid(
            at,
            format!(
                "{:?}: {what} is {} m above the ground, closer than r_safe = {r_safe} m (z is down)",
                p.to_array(),
                -p.z
            ),
        ));
    }
    for b in buildings {
        let n = b.nearest(p);
        if n.inside {
            return Err(invalid(at, format!("{:?}: {what} is inside building {}", p.to_array(), b.id())));
        }
        if n.distance < r_safe {
            return Err(invalid(
                at,
                format!(
                    "{:?}: {what} is {:.3} m from building {}, closer than r_safe = {r_safe} m",
                    p.to_array(),
                    n.distance,
                    b.id()
                ),
            ));
        }
    }
    Ok(())
}

/// The intruders, compiled (a random walk is sampled to `until`).
pub(crate) fn intruders(c: &MissionConfig, until: f64) -> Result<Vec<Intruder>, Invalid> {
    let mut out: Vec<Intruder> = Vec::new();
    for (i, spec) in c.intruders.iter().enumerate() {
        let at = FieldPath::root().key("intruder").index(i);
        if out.iter().any(|x| x.id == spec.id) {
            return Err(invalid(at.key("id"), format!("\"{}\": an intruder with this id is already defined", spec.id)));
        }
        if !(spec.radius > 0.0 && spec.radius <= 20.0) {
            return Err(invalid(at.key("radius"), format!("{}: must lie in (0, 20] m", spec.radius)));
        }
        let given = [spec.path.is_some(), !spec.waypoints.is_empty(), spec.random_walk.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(invalid(
                at.key("id"),
                format!("\"{}\": give exactly one of path, [[intruder.waypoint]] or random_walk", spec.id),
            ));
        }
        let motion = if let Some(p) = &spec.path {
            Motion::Path(Path::new(p).map_err(|e| match e {
                crate::path::PathError::Field { segment, field, value, why } => {
                    let base = at.key("path");
                    let fp = match segment {
                        Some(s) => base.key("segment").index(s).key(field),
                        None => base.key(field),
                    };
                    invalid(fp, format!("{value}: {why}"))
                }
            })?)
        } else if let Some(w) = &spec.random_walk {
            let wat = at.key("random_walk");
            let start = finite3(wat.key("start"), w.start)?;
            let min = finite3(wat.key("min"), w.min)?;
            let max = finite3(wat.key("max"), w.max)?;
            // The walk keeps its altitude: a flat box is fine, a box without area is not.
            if !(min.x < max.x && min.y < max.y && min.z <= max.z) {
                return Err(invalid(
                    wat.key("max"),
                    format!("{:?}: must exceed min = {:?} in x and y, and not be below it in z", w.max, w.min),
                ));
            }
            if !(start.cmpge(min).all() && start.cmple(max).all()) {
                return Err(invalid(wat.key("start"), format!("{:?}: must lie inside [min, max]", w.start)));
            }
            positive(wat.key("speed"), w.speed)?;
            if !(w.turn_rate_deg >= 0.0 && w.turn_rate_deg.is_finite()) {
                return Err(invalid(
                    wat.key("turn_rate_deg"),
                    format!("{}: must be zero or positive", w.turn_rate_deg),
                ));
            }
            let h = w.heading_deg.to_radians();
            Motion::Walk(random_walk(
                start,
                h,
                Bounds { min, max },
                w.speed,
                w.turn_rate_deg.to_radians(),
                w.seed,
                until,
            ))
        } else {
            let mut points: Vec<TimedPoint> = Vec::new();
            for (j, wp) in spec.waypoints.iter().enumerate() {
                let wat = at.key("waypoint").index(j);
                let p = finite3(wat.key("position"), wp.position)?;
                if !(wp.time >= 0.0 && wp.time.is_finite()) || points.last().is_some_and(|last| wp.time <= last.t) {
                    return Err(invalid(
                        wat.key("time"),
                        format!("{}: waypoint times must be zero or more and increase", wp.time),
                    ));
                }
                points.push(TimedPoint { t: wp.time, p });
            }
            Motion::Waypoints(points)
        };
        out.push(Intruder { id: spec.id.clone(), radius: spec.radius, motion });
    }
    Ok(out)
}

pub(crate) fn uavs(
    c: &MissionConfig,
    buildings: &[Building],
    targets: &[Target],
    formations: Option<&Formations>,
    leader: Option<&Path>,
) -> Result<Vec<Uav>, Invalid> {
    let root = FieldPath::root();
    let r_safe = c.params.r_safe;
    if c.uavs.is_empty() {
        return Err(invalid(root.key("uav"), "the mission has no [[uav]]"));
    }
    let mut out: Vec<Uav> = Vec::new();
    for (i, spec) in c.uavs.iter().enumerate() {
        let at = root.key("uav").index(i);
        let start = finite3(at.key("start"), spec.start)?;
        check_clear(at.key("start"), "the start", start, buildings, r_safe)?;
        if let Some(other) = out.iter().find(|u| u.start.distance(start) < 2.0 * r_safe) {
            return Err(invalid(
                at.key("start"),
                format!(
                    "{:?}: starts {:.3} m from UAV {}, closer than 2 r_safe = {} m",
                    spec.start,
                    other.start.distance(start),
                    other.id,
                    2.0 * r_safe
                ),
            ));
        }
        if spec.tasks.is_empty() {
            return Err(invalid(at.key("task"), "a UAV needs at least one [[uav.task]]"));
        }
        let mut tasks = Vec::new();
        let mut previous = 0.0;
        for (j, task) in spec.tasks.iter().enumerate() {
            let tat = at.key("task").index(j);
            let (arrive, until) = task_times(task);
            let time_key = if matches!(task, TaskSpec::Waypoint { .. }) { "time" } else { "arrive" };
            if !arrive.is_finite() || arrive <= previous {
                let why = if j == 0 {
                    "must be after the mission start (t = 0)".to_string()
                } else {
                    format!("must be after the previous task ends at {previous} s")
                };
                return Err(invalid(tat.key(time_key), format!("{arrive}: {why}")));
            }
            let compiled = match task {
                TaskSpec::Waypoint { position, velocity, time } => {
                    let p = finite3(tat.key("position"), *position)?;
                    let v = finite3(tat.key("velocity"), *velocity)?;
                    check_clear(tat.key("position"), "the waypoint", p, buildings, r_safe)?;
                    if v.length() > c.params.v_max {
                        return Err(invalid(
                            tat.key("velocity"),
                            format!(
                                "{velocity:?}: its speed {} m/s exceeds v_max = {} m/s",
                                v.length(),
                                c.params.v_max
                            ),
                        ));
                    }
                    Task::Waypoint { position: p, velocity: v, time: *time }
                }
                TaskSpec::Formation { .. } => {
                    let Some(f) = formations else {
                        return Err(invalid(tat.key("kind"), "\"formation\": the config defines no [[formation]]"));
                    };
                    if let Some(name) = f.has_slot_everywhere(spec.id) {
                        return Err(invalid(
                            tat.key("kind"),
                            format!("\"formation\": formation \"{name}\" has no slot for UAV {}", spec.id),
                        ));
                    }
                    let end = leader.map_or(arrive, Path::end_time);
                    Task::Formation { arrive, until: until.unwrap_or(end.max(arrive)) }
                }
                TaskSpec::Follow { target, offset, .. } => {
                    let Some(index) = targets.iter().position(|x| &x.id == target) else {
                        let known: Vec<&str> = targets.iter().map(|x| x.id.as_str()).collect();
                        return Err(invalid(
                            tat.key("target"),
                            format!("\"{target}\": no [[target]] has this id (known: {known:?})"),
                        ));
                    };
                    let offset = finite3(tat.key("offset"), *offset)?;
                    let end = targets[index].path.end_time();
                    Task::Follow { target: index, offset, arrive, until: until.unwrap_or(end.max(arrive)) }
                }
            };
            let end = compiled.end_time();
            if !end.is_finite() || end < arrive {
                return Err(invalid(tat.key("until"), format!("{end}: must not be before arrive = {arrive}")));
            }
            previous = end;
            tasks.push(compiled);
        }
        out.push(Uav { id: spec.id, start, tasks });
    }
    Ok(out)
}
