//! A validated mission: loading with precise errors, the compiled world, and each UAV's targets in time.

use glam::DVec3;

use crate::building::{Building, BuildingSpec};
use crate::config::MissionConfig;
use crate::error::{ConfigError, FieldPath, invalid, line_col, span_of};
use crate::feasibility::{Limits, least_time, least_time_along};
use crate::formation::Formations;
use crate::intruder::Intruder;
use crate::path::{Path, PathError, PathState, rotate_offset, rotate_offset_rate};
use crate::task::{Target, Task, Uav};

/// The longest mission flown, s: a longer one is a typo (`end_time = 1e300` ran for ever).
pub const MAX_END_TIME: f64 = 1.0e6;

/// Position and velocity a UAV is asked to have.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TargetState {
    pub p: DVec3,
    pub v: DVec3,
}

/// One task of one UAV as a leg in time.
#[derive(Debug, Clone, PartialEq)]
pub struct LegTime {
    /// The task's index.
    pub task: usize,
    /// When the leg starts (the previous task's end, or 0) and when its goal is due, s.
    pub from: f64,
    pub due: f64,
    /// The least time v_max and a_max allow for it: on the straight line ([`least_time`]) or, round
    /// buildings, along its route ([`least_time_along`]): a point mass's bound, which no planner
    /// can beat, s. The planner's own chain along the route (`route::least_time`) needs more;
    /// `launcher check` says how much.
    pub least: f64,
    /// The shortest route round the buildings, if the straight line is not clear ([`route`]).
    pub route: Option<route::Route>,
    /// Why no route reaches the goal, if none does.
    pub unreachable: Option<route::RouteError>,
    /// Where the leg starts and ends, and with which velocities.
    pub start: TargetState,
    pub goal: TargetState,
}

impl LegTime {
    /// The time the config gives the leg, s.
    pub fn available(&self) -> f64 {
        self.due - self.from
    }
}

/// A mission that passed every check.
#[derive(Debug, Clone)]
pub struct Mission {
    pub config: MissionConfig,
    pub buildings: Vec<Building>,
    pub leader: Option<Path>,
    /// Named moving targets, in config order.
    pub targets: Vec<Target>,
    /// Bodies moving through the mission without taking part, in config order.
    pub intruders: Vec<Intruder>,
    pub formations: Option<Formations>,
    pub uavs: Vec<Uav>,
    /// When the mission ends, s.
    pub end_time: f64,
}

impl Mission {
    /// Parses and validates `text`; `file` names it in errors.
    pub fn from_toml(file: &str, text: &str) -> Result<Mission, ConfigError> {
        let config: MissionConfig = toml::from_str(text).map_err(|e| {
            let span = e.span().map(|s| refine_unknown_field(text, e.message(), s));
            let (line, column) = match span {
                Some(span) => {
                    let (l, c) = line_col(text, span.start);
                    (Some(l), Some(c))
                }
                None => (None, None),
            };
            ConfigError {
                file: file.to_string(),
                line,
                column,
                field: String::new(),
                message: e.message().trim().to_string(),
            }
        })?;
        Mission::from_config(config).map_err(|inv| {
            let (line, column) = match span_of(text, &inv.path) {
                Some(span) => {
                    let (l, c) = line_col(text, span.start);
                    (Some(l), Some(c))
                }
                None => (None, None),
            };
            ConfigError { file: file.to_string(), line, column, field: inv.path.to_string(), message: inv.message }
        })
    }

    fn from_config(config: MissionConfig) -> Result<Mission, crate::error::Invalid> {
        let root = FieldPath::root();
        crate::validate::params(&config)?;
        crate::validate::uav_ids(&config)?;
        let buildings = crate::validate::buildings(&config)?;
        let path_err = |base: FieldPath| {
            move |e: PathError| match e {
                PathError::Field { segment, field, value, why } => {
                    let p = match segment {
                        Some(i) => base.key("segment").index(i).key(field),
                        None => base.key(field),
                    };
                    invalid(p, format!("{value}: {why}"))
                }
            }
        };
        let leader = match &config.leader {
            Some(spec) => Some(Path::new(spec).map_err(path_err(root.key("leader")))?),
            None => None,
        };
        let mut targets = Vec::new();
        for (i, t) in config.targets.iter().enumerate() {
            let base = root.key("target").index(i);
            if targets.iter().any(|x: &Target| x.id == t.id) {
                return Err(invalid(base.key("id"), format!("\"{}\": a target with this id is already defined", t.id)));
            }
            targets.push(Target { id: t.id.clone(), path: Path::new(&t.path).map_err(path_err(base.key("path")))? });
        }
        let formations = crate::formation::compile(&config, leader.is_some())?;
        let uavs = crate::validate::uavs(&config, &buildings, &targets, formations.as_ref(), leader.as_ref())?;
        let last_task_end = uavs.iter().flat_map(|u| u.tasks.iter().map(Task::end_time)).fold(0.0, f64::max);
        let end_time = match config.mission.end_time {
            Some(t) if !(t > 0.0 && t.is_finite()) => {
                return Err(invalid(root.key("mission").key("end_time"), format!("{t}: must be positive")));
            }
            Some(t) if t > MAX_END_TIME => {
                return Err(invalid(
                    root.key("mission").key("end_time"),
                    format!("{t:?}: at most {MAX_END_TIME} s (11.6 days) is flown"),
                ));
            }
            Some(t) if t < last_task_end => {
                return Err(invalid(
                    root.key("mission").key("end_time"),
                    format!("{t}: ends before the last task ends at {last_task_end} s"),
                ));
            }
            Some(t) => t,
            None if last_task_end + 5.0 > MAX_END_TIME => {
                return Err(invalid(
                    root.key("mission").key("end_time"),
                    format!(
                        "unset: the last task ends at {last_task_end} s, beyond the {MAX_END_TIME} s that is flown"
                    ),
                ));
            }
            None => last_task_end + 5.0,
        };
        let intruders = crate::validate::intruders(&config, end_time)?;
        let mission = Mission { config, buildings, leader, targets, intruders, formations, uavs, end_time };
        mission.check_deadlines()?;
        Ok(mission)
    }

    /// Every task of UAV `uav` (index) as a leg from the previous task's end state (the start, at
    /// rest, for the first) to its arrival state, with its route round the buildings and the least
    /// time the limits allow along it.
    pub fn legs(&self, uav: usize) -> Vec<LegTime> {
        let Some(u) = self.uavs.get(uav) else { return Vec::new() };
        let lim = self.limits();
        let map = self.route_map();
        let (mut from, mut from_v, mut from_t) = (u.start, DVec3::ZERO, 0.0);
        let mut out = Vec::new();
        for (j, task) in u.tasks.iter().enumerate() {
            let due = task.arrival_time();
            let Some(goal) = self.target_state(uav, j, due) else { break };
            let (route, unreachable, least) = match map.route(from, goal.p) {
                Ok(r) if r.is_direct() => (None, None, least_time(from, from_v, goal.p, goal.v, &lim)),
                Ok(r) => {
                    let n = r.points.len();
                    let first = (r.points[1] - r.points[0]).normalize_or_zero();
                    let last = (r.points[n - 1] - r.points[n - 2]).normalize_or_zero();
                    let least = least_time_along(r.length(), (from, from_v, first), (goal.p, goal.v, last), &lim);
                    (Some(r), None, least)
                }
                // Beyond the route layer's bounds: judged on the straight line alone.
                Err(route::RouteError::Far) => (None, None, least_time(from, from_v, goal.p, goal.v, &lim)),
                Err(e) => (None, Some(e), least_time(from, from_v, goal.p, goal.v, &lim)),
            };
            let start = TargetState { p: from, v: from_v };
            out.push(LegTime { task: j, from: from_t, due, least, route, unreachable, start, goal });
            let end = task.end_time();
            let Some(last) = self.target_state(uav, j, end) else { break };
            (from, from_v, from_t) = (last.p, last.v, end);
        }
        out
    }

    /// The buildings as the route layer sees them: grown by the plans' clearance (r_safe and the
    /// separation margin), turned round [`route::PAD`] farther out, under the ceiling if any,
    /// keeping right by twice the clearance. The planner routes over the same map (`planner::Core`).
    pub fn route_map(&self) -> route::Map {
        let prisms: Vec<route::Prism> = self.buildings.iter().map(|b| prism(b.spec())).collect();
        let c = &self.config;
        let clearance = c.params.r_safe + c.planner.separation_margin;
        let lane = 2.0 * clearance;
        route::Map::new(&prisms, route::Clearance { clearance, pad: route::PAD, ceiling: c.params.ceiling, lane })
    }

    /// The planner's chain along `route` from `v0` to `v1`, its least time (s), with turns kept
    /// clear of the buildings as the planner keeps them (`route::chain`'s `keeps_clear`): what a
    /// deadline should leave room for.
    pub fn chain_time(&self, route: &route::Route, v0: DVec3, v1: DVec3) -> Option<f64> {
        let clearance = self.config.params.r_safe + self.config.planner.separation_margin;
        let keeps_clear = |x: &taug::Trajectory| {
            (0..=16).all(|i| {
                let p = x.state(x.t_start() + x.duration() * i as f64 / 16.0).p;
                self.buildings.iter().all(|b| b.distance(p) >= clearance)
            })
        };
        route::least_time_checked(&route.points, v0, v1, &self.route_limits(), keeps_clear)
    }

    /// The limits a route's timing keeps to: the plans' (`limits`) and the planner's couplings.
    pub fn route_limits(&self) -> route::Limits {
        let lim = self.limits();
        let pl = &self.config.planner;
        route::Limits { v_max: lim.v_max, a_max: lim.a_max, a_climb: lim.a_climb, k_min: pl.k_min, k_max: pl.k_max }
    }

    /// The limits every plan keeps to: the params' speed and acceleration, and the vehicle's climb.
    pub fn limits(&self) -> Limits {
        crate::feasibility::limits_of(&self.config.params, &self.config.vehicle)
    }

    pub fn name(&self) -> &str {
        &self.config.mission.name
    }

    /// The UAV with this id.
    pub fn uav(&self, id: u32) -> Option<&Uav> {
        self.uavs.iter().find(|u| u.id == id)
    }

    /// The leader's state at `t`.
    pub fn leader_state(&self, t: f64) -> Option<PathState> {
        self.leader.as_ref().map(|l| l.state(t))
    }

    /// The state task `task` of UAV `uav` (indices) asks for at time `t`: fixed for a
    /// waypoint, the moving slot or target otherwise.
    pub fn target_state(&self, uav: usize, task: usize, t: f64) -> Option<TargetState> {
        let u = self.uavs.get(uav)?;
        match *u.tasks.get(task)? {
            Task::Waypoint { position, velocity, .. } => Some(TargetState { p: position, v: velocity }),
            Task::Formation { .. } => {
                let leader = self.leader_state(t)?;
                let (offset, offset_rate) = self.formations.as_ref()?.offset(u.id, t)?;
                Some(moving_slot(&leader, offset, offset_rate))
            }
            Task::Follow { target, offset, .. } => {
                let s = self.targets.get(target)?.path.state(t);
                Some(moving_slot(&s, offset, DVec3::ZERO))
            }
        }
    }

    /// The path a tracking task follows (the leader's or its target's); None for waypoints.
    pub fn task_path(&self, uav: usize, task: usize) -> Option<&Path> {
        match *self.uavs.get(uav)?.tasks.get(task)? {
            Task::Waypoint { .. } => None,
            Task::Formation { .. } => self.leader.as_ref(),
            Task::Follow { target, .. } => self.targets.get(target).map(|x| &x.path),
        }
    }

    /// The index of the task UAV `uav` works on at time `t` (the first whose end is still ahead), if any.
    pub fn task_at(&self, uav: usize, t: f64) -> Option<usize> {
        self.uavs.get(uav)?.tasks.iter().position(|task| t < task.end_time())
    }

    /// The nearest building surface point to `p` over all buildings.
    pub fn nearest_building(&self, p: DVec3) -> Option<(usize, crate::building::Nearest)> {
        self.buildings
            .iter()
            .enumerate()
            .map(|(i, b)| (i, b.nearest(p)))
            .min_by(|a, b| a.1.distance.total_cmp(&b.1.distance))
    }
}

impl Mission {
    /// Every deadline leaves at least the least time its leg needs (to a microsecond's rounding).
    fn check_deadlines(&self) -> Result<(), crate::error::Invalid> {
        let p = &self.config.params;
        let lim = self.limits();
        let climb = if lim.a_climb < lim.a_max {
            format!(" (climbs {:.2} m/s², what the vehicle's rotors leave)", lim.a_climb)
        } else {
            String::new()
        };
        for (i, u) in self.uavs.iter().enumerate() {
            for leg in self.legs(i) {
                let waypoint = matches!(u.tasks[leg.task], Task::Waypoint { .. });
                let task = FieldPath::root().key("uav").index(i).key("task").index(leg.task);
                let clearance = p.r_safe + self.config.planner.separation_margin;
                if let Some(ceiling) = p.ceiling
                    && -leg.goal.p.z > ceiling
                {
                    let key = if waypoint { "position" } else { "arrive" };
                    return Err(invalid(
                        task.key(key),
                        format!(
                            "{:?}: UAV {}'s goal is at {:.2} m, above the ceiling of {ceiling} m (params.ceiling)",
                            leg.goal.p.to_array(),
                            u.id,
                            -leg.goal.p.z
                        ),
                    ));
                }
                match leg.unreachable {
                    Some(route::RouteError::GoalBlocked { prism }) => {
                        let key = if waypoint { "position" } else { "arrive" };
                        return Err(invalid(
                            task.key(key),
                            format!(
                                "{:?}: UAV {}'s goal is within the plans' clearance ({clearance:.2} m: r_safe + \
                                 planner.separation_margin) of building {}, where no plan may go",
                                leg.goal.p.to_array(),
                                u.id,
                                self.buildings[prism].id()
                            ),
                        ));
                    }
                    Some(route::RouteError::Unreachable) => {
                        let key = if waypoint { "position" } else { "arrive" };
                        let under = p.ceiling.map_or(String::new(), |c| format!(" under the ceiling of {c} m"));
                        return Err(invalid(
                            task.key(key),
                            format!(
                                "{:?}: no route reaches UAV {}'s goal from {:?}{under} keeping {clearance:.2} m from \
                                 every building: it is enclosed",
                                leg.goal.p.to_array(),
                                u.id,
                                leg.start.p.to_array()
                            ),
                        ));
                    }
                    Some(route::RouteError::Far) | None => {}
                }
                if leg.available() < leg.least - 1e-6 {
                    let key = if waypoint { "time" } else { "arrive" };
                    let at = task.key(key);
                    let along = leg.route.as_ref().map_or(String::new(), |r| {
                        format!(
                            " along the shortest route round the buildings ({:.1} m, {} corners; the straight line is \
                             {:.1} m)",
                            r.length(),
                            r.corners().len(),
                            leg.start.p.distance(leg.goal.p)
                        )
                    });
                    return Err(invalid(
                        at,
                        format!(
                            "{}: UAV {} has {:.3} s for this leg (from t = {} s) but needs at least {:.3} s{along} \
                             within v_max = {} m/s and a_max = {} m/s²{climb}; the earliest feasible {key} is {:.3} s",
                            leg.due,
                            u.id,
                            leg.available(),
                            leg.from,
                            leg.least,
                            p.v_max,
                            p.a_max,
                            leg.from + leg.least
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A building as the route layer's prism: a cone as its base's cylinder.
fn prism(spec: &BuildingSpec) -> route::Prism {
    match *spec {
        BuildingSpec::Cuboid { center, size, height, yaw_deg, .. } => route::Prism {
            footprint: route::Footprint::Rect {
                center,
                half: [size[0] / 2.0, size[1] / 2.0],
                yaw: yaw_deg.to_radians(),
            },
            top: height,
        },
        BuildingSpec::Cone { center, radius, height, .. } | BuildingSpec::Cylinder { center, radius, height, .. } => {
            route::Prism { footprint: route::Footprint::Circle { center, radius }, top: height }
        }
    }
}

/// serde reports an unknown field inside a tagged table at the table; point at the key instead.
fn refine_unknown_field(text: &str, message: &str, span: std::ops::Range<usize>) -> std::ops::Range<usize> {
    let Some(name) = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) else {
        return span;
    };
    crate::error::key_spans(text, name).into_iter().find(|k| k.start >= span.start).unwrap_or(span)
}

/// Slot at `offset` (heading frame) of a moving point: p + R(ψ) o, v + ψ̇ R'(ψ) o + R(ψ) ȯ.
pub fn moving_slot(s: &PathState, offset: DVec3, offset_rate: DVec3) -> TargetState {
    TargetState {
        p: s.p + rotate_offset(offset, s.heading),
        v: s.v + s.heading_rate * rotate_offset_rate(offset, s.heading) + rotate_offset(offset_rate, s.heading),
    }
}
