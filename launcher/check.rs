//! `launcher check CONFIG`: validates a mission config and prints what it encodes.

use std::path::PathBuf;

use clap::Args;
use scenario::{BuildingSpec, Mission, Task};

use crate::Failure;

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The mission config (TOML), e.g. configs/urban.toml.
    pub config: PathBuf,
}

/// About the least time one tau-G segment needs for `leg` of UAV `uav`.
fn leg_segment_time(m: &Mission, uav: usize, leg: &scenario::LegTime, s: &planner::Settings) -> Option<f64> {
    let u = &m.uavs[uav];
    let (p0, v0) = match leg.task {
        0 => (u.start, glam::DVec3::ZERO),
        j => {
            let end = m.target_state(uav, j - 1, leg.from)?;
            (end.p, end.v)
        }
    };
    let goal = m.target_state(uav, leg.task, leg.due)?;
    planner::least_segment_time(p0, v0, goal.p, goal.v, leg.least, s)
}

fn v3(v: glam::DVec3) -> String {
    format!("({}, {}, {})", fmt(v.x), fmt(v.y), fmt(v.z))
}

/// Short numbers for people: up to two decimals, no trailing zeros.
fn fmt(x: f64) -> String {
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let m = app::cli::load_mission(&args.config)?;
    let mut o = String::new();
    let c = &m.config;
    let p = &c.params;
    say!(o, "{}: valid", args.config.display());
    say!(o, "mission {}: {}", m.name(), c.mission.description);
    say!(
        o,
        "  seed {}, ends at {} s, physics step {} s, solver {}",
        c.mission.seed,
        fmt(m.end_time),
        c.physics.step,
        c.planner.solver
    );
    say!(
        o,
        "  r_safe {} m, r_collision {} m, r_comm {} m, r_view {} m, v_max {} m/s, a_max {} m/s², ts {} s",
        p.r_safe,
        p.r_collision,
        p.r_comm,
        p.r_view,
        p.v_max,
        p.a_max,
        p.ts
    );
    if let Some(ceiling) = p.ceiling {
        say!(o, "  ceiling {} m: routes round the buildings stay below it", fmt(ceiling));
    }
    let climb = m.limits().a_climb;
    if climb < p.a_max {
        say!(
            o,
            "  climbs at most {} m/s²: the vehicle's thrust-to-weight ratio is {} ({} % of full thrust planned)",
            fmt(climb),
            fmt(m.config.vehicle.thrust_to_weight()),
            fmt(100.0 * scenario::THRUST_HEADROOM)
        );
    }
    // On sensing alone, a building is first seen r_view away: at v_max the plan must turn or stop
    // within what is left after the clearance.
    let stop = p.v_max * p.v_max / (2.0 * p.a_max) + p.v_max * p.ts;
    if !c.planner.use_map && stop > p.r_view - p.r_safe {
        say!(
            o,
            "  warning: sensing only, and at v_max the UAV needs {} m to stop (v_max²/(2 a_max) + v_max ts), more than r_view - r_safe = {} m: a wall first seen at the edge of view may be reached before a plan can turn",
            fmt(stop),
            fmt(p.r_view - p.r_safe)
        );
    }
    // Without the hand-over, two UAVs closing at 2 v_max hear each other's plans up to a sampling
    // period and the radio's delay after they come into range: what is left must hold both
    // stopping distances and R_safe.
    let range = c.comm.range_or(p.r_comm);
    let delay = c.planner.delay_bound.unwrap_or_else(|| c.comm.delay_bound(1.0 / c.physics.sense_rate));
    let unheard = 2.0 * p.v_max * (p.ts + delay);
    let need = unheard + p.v_max * p.v_max / p.a_max + p.r_safe;
    if !c.comm.hand_over && need > range {
        say!(
            o,
            "  warning: two UAVs closing at 2 v_max cover {} m before each hears the other's plan (sent every ts = {} s, up to {} s on the way) and need {} m more to stop apart: {} m in all, more than the radio's range {} m",
            fmt(unheard),
            fmt(p.ts),
            fmt(delay),
            fmt(need - unheard),
            fmt(need),
            fmt(range)
        );
    }
    let sensor = c.sensor;
    if sensor != scenario::Sensor::default() {
        say!(
            o,
            "  sensor: {} rays, field of view {}° centred on the direction of flight, {} % of returns missed",
            sensor.rays,
            fmt(sensor.fov_deg),
            fmt(100.0 * sensor.miss)
        );
    }
    if sensor.fov_deg < 360.0 && !m.intruders.is_empty() {
        say!(
            o,
            "  warning: the sensor's field of view is {}°: an intruder (the mission has {}) coming from outside it is not seen until it enters it",
            fmt(sensor.fov_deg),
            m.intruders.len()
        );
    }
    say!(o, "buildings ({}):", m.buildings.len());
    for b in &m.buildings {
        let [x, y] = b.spec().center();
        let dims = match b.spec() {
            BuildingSpec::Cuboid { size, yaw_deg, .. } => {
                format!(
                    "{} x {} m{}",
                    fmt(size[0]),
                    fmt(size[1]),
                    if *yaw_deg != 0.0 { format!(", yaw {yaw_deg} deg") } else { String::new() }
                )
            }
            BuildingSpec::Cone { radius, .. } | BuildingSpec::Cylinder { radius, .. } => {
                format!("radius {} m", fmt(*radius))
            }
        };
        say!(
            o,
            "  {:<4} {:<8} centre ({}, {}), {dims}, {} m tall",
            b.id(),
            b.spec().kind(),
            fmt(x),
            fmt(y),
            fmt(b.spec().height())
        );
    }
    if let Some(l) = &m.leader {
        let end = l.end_state();
        let arcs: Vec<String> = l
            .arcs()
            .iter()
            .map(|a| format!("arc around ({}, {}) radius {} m", fmt(a.center.x), fmt(a.center.y), fmt(a.radius)))
            .collect();
        say!(
            o,
            "leader: {} -> {} s ({} s), {} segments{}; ends at {} at {} m/s",
            fmt(l.start_time()),
            fmt(l.end_time()),
            fmt(l.end_time() - l.start_time()),
            c.leader.as_ref().map_or(0, |s| s.segments.len()),
            if arcs.is_empty() { String::new() } else { format!("; {}", arcs.join(", ")) },
            v3(end.p),
            fmt(end.v.length())
        );
    }
    for scenario::Target { id, path } in &m.targets {
        say!(
            o,
            "target {id}: {} -> {} s, ends at {}",
            fmt(path.start_time()),
            fmt(path.end_time()),
            v3(path.end_state().p)
        );
    }
    let d = &m.config.disturbance;
    if !d.is_calm() {
        say!(
            o,
            "disturbance: wind {} m/s with {} m/s gusts ({} s), noise {} m / {} m/s / {} m (position, velocity, scan), \
             controller mass and inertia off by {} and {}",
            v3(glam::DVec3::from_array(d.wind_mean)),
            fmt(d.gust_std),
            fmt(d.gust_time),
            fmt(d.position_noise_std),
            fmt(d.velocity_noise_std),
            fmt(d.obstacle_noise_std),
            fmt(d.mass_error),
            fmt(d.inertia_error)
        );
    }
    for x in &m.intruders {
        let how = match &x.motion {
            scenario::Motion::Path(p) => format!("a path from {} s to {} s", fmt(p.start_time()), fmt(p.end_time())),
            scenario::Motion::Waypoints(w) => format!(
                "{} timed waypoints from {} s to {} s",
                w.len(),
                fmt(w.first().map_or(0.0, |p| p.t)),
                fmt(w.last().map_or(0.0, |p| p.t))
            ),
            scenario::Motion::Walk(_) => "a seeded random walk".to_string(),
        };
        say!(
            o,
            "intruder {}: radius {} m, on {how}; at t = 0 at {}, at the end ({} s) at {}",
            x.id,
            fmt(x.radius),
            v3(x.state(0.0).p),
            fmt(m.end_time),
            v3(x.state(m.end_time).p)
        );
    }
    if let Some(f) = &m.formations {
        let mut parts = vec![format!("{} from the start", f.formations[f.initial].name)];
        parts.extend(
            f.changes.iter().map(|ch| format!("{} ({} -> {} s)", f.formations[ch.to].name, fmt(ch.start), fmt(ch.end))),
        );
        say!(o, "formations: {}", parts.join(", then "));
    }
    say!(o, "UAVs ({}):", m.uavs.len());
    let settings = brain::setup::settings(&m, None);
    let mut warnings = Vec::new();
    let mut legs_round_buildings = 0;
    for (ui, u) in m.uavs.iter().enumerate() {
        say!(o, "  U{} starts at {}", u.id, v3(u.start));
        let legs = m.legs(ui);
        for (i, t) in u.tasks.iter().enumerate() {
            let what = match *t {
                Task::Waypoint { position, velocity, time } => {
                    format!("waypoint {} with velocity {} at {} s", v3(position), v3(velocity), fmt(time))
                }
                Task::Formation { arrive, until } => {
                    format!("formation slot: arrive at {} s, keep it until {} s", fmt(arrive), fmt(until))
                }
                Task::Follow { target, offset, arrive, until } => format!(
                    "follow {} at offset {}: arrive at {} s, until {} s",
                    m.targets[target].id,
                    v3(offset),
                    fmt(arrive),
                    fmt(until)
                ),
            };
            say!(o, "     {}. {what}", i + 1);
            if let Some(leg) = legs.iter().find(|l| l.task == i)
                && let Some(route) = &leg.route
            {
                // Round the buildings: the config is checked against the point mass along the
                // route; the planner's chain through its corners needs more, worth knowing first.
                let chain = m.chain_time(route, leg.start.v, leg.goal.v);
                legs_round_buildings += 1;
                say!(
                    o,
                    "        leg {} s from t = {} s; route {} m round the buildings ({} corners; the straight line \
                     is {} m through them); least along it {} s{}",
                    fmt(leg.available()),
                    fmt(leg.from),
                    fmt(route.length()),
                    route.corners().len(),
                    fmt(leg.start.p.distance(leg.goal.p)),
                    fmt(leg.least),
                    chain.map_or(String::new(), |c| format!(", the planner's chain along it about {} s", fmt(c)))
                );
                if chain.is_some_and(|c| c > leg.available()) {
                    warnings.push(format!(
                        "warning: U{} task {}: {} s is feasible along the route but shorter than the planner's \
                         chain through its corners needs (about {} s); the planner will try the straight line \
                         with a via point and, failing that, fly the route at its fastest and report the \
                         arrival as missed",
                        u.id,
                        i + 1,
                        fmt(leg.available()),
                        fmt(chain.unwrap_or(0.0))
                    ));
                }
            } else if let Some(leg) = legs.iter().find(|l| l.task == i) {
                // The point-mass bound is what the config is checked against; one tau-G segment
                // usually needs more, which is worth knowing before flying.
                let segment = leg_segment_time(&m, ui, leg, &settings);
                say!(
                    o,
                    "        leg {} s from t = {} s; least within the limits {} s{}",
                    fmt(leg.available()),
                    fmt(leg.from),
                    fmt(leg.least),
                    segment.map_or(String::new(), |s| format!(", one tau-G segment about {} s", fmt(s)))
                );
                if segment.is_some_and(|s| s > leg.available()) {
                    warnings.push(format!(
                        "warning: U{} task {}: {} s is feasible for the vehicle but shorter than one tau-G segment \
                         needs (about {} s); the planner will try via points and, failing that, arrive late and \
                         report the arrival as missed",
                        u.id,
                        i + 1,
                        fmt(leg.available()),
                        fmt(segment.unwrap_or(0.0))
                    ));
                }
            }
        }
    }
    let blind_routes = if c.planner.use_map { 0 } else { legs_round_buildings };
    if blind_routes > 0 {
        warnings.push(format!(
            "warning: sensing only: {blind_routes} leg(s) above go round buildings the UAVs do not know; each finds its \
             detour only as the walls come into view (r_view = {} m), so a deadline checked along the shortest route \
             may be missed (flown late, reported in missed_arrivals); leave such legs room, or plan with the map",
            fmt(p.r_view)
        ));
    }
    for w in &warnings {
        say!(o, "{w}");
    }
    crate::emit(&o)
}
