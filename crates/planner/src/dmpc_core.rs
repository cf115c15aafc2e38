//! The DMPC baseline as a per-UAV state machine with the DRHO core's shape: events in, actions out.
//!
//! Every receding period h it solves one QP (`dmpc.rs`) from its observed state (the flown
//! track's, corrected towards the measurement) towards the task's goal position, flies the
//! first input (the vehicle tracks the double-integrator trajectory of the inputs) and
//! broadcasts its Np predicted positions. DMPC tracks positions, not arrival times: towards a
//! 4D waypoint it heads for the position and waits there; a moving target's
//! goal is its position predicted at the end of the horizon (MATH.md 7).
//!
//! Timed (MATH.md 10, `--planner dmpc-timed`): the same QP tracks, over the whole horizon, a
//! reference that meets each goal's arrival time and velocity: the minimum-jerk (quintic)
//! segment from the current state (and last input) to the goal state at its time, recomputed
//! every period, continued past the time at the goal's velocity (a moving target: as it is
//! predicted); the step that lands on an arrival time is weighted `q_ref_pin`.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::Trajectory;

use crate::body::{Bodies, BodyModel, BodySeen, constant_velocity};
use crate::dmpc::{Blocker, DmpcConfig, DmpcProblem, DmpcSolution, RefPoint};
use crate::drho::{Unmet, UnmetReason};
use crate::goal::{Goal, GoalState, TargetSeen};
use crate::neighbour::{Neighbour, Party};
use crate::obstacle::{Obstacles, Solid};

/// A DMPC broadcast: the sender's predicted positions at `t + (k + 1) h`, k = 0..Np.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionMessage {
    pub id: u32,
    pub t: f64,
    pub h: f64,
    pub position: [f64; 3],
    pub positions: Vec<[f64; 3]>,
}

/// What the vehicle follows: the double integrator from (p0, v0) at t0 under the inputs, one per
/// step h, the last held; past the horizon it coasts at the final velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DmpcTrack {
    pub t0: f64,
    pub h: f64,
    pub p0: [f64; 3],
    pub v0: [f64; 3],
    pub inputs: Vec<[f64; 3]>,
    pub steps: usize,
}

impl DmpcTrack {
    /// Position, velocity, acceleration at absolute time t.
    pub fn state(&self, t: f64) -> (DVec3, DVec3, DVec3) {
        let (mut p, mut v) = (DVec3::from_array(self.p0), DVec3::from_array(self.v0));
        let mut tau = (t - self.t0).max(0.0);
        for j in 0..self.steps {
            let u = DVec3::from_array(self.inputs[j.min(self.inputs.len().saturating_sub(1))]);
            let dt = tau.min(self.h);
            if tau <= self.h {
                return (p + v * dt + u * (0.5 * dt * dt), v + u * dt, u);
            }
            p += v * self.h + u * (0.5 * self.h * self.h);
            v += u * self.h;
            tau -= self.h;
        }
        (p + v * tau, v, DVec3::ZERO)
    }
}

/// What the DMPC core asks its owner to do.
#[derive(Debug, Clone, PartialEq)]
pub enum DmpcAction {
    /// Fly this track and broadcast the prediction.
    Fly(DmpcTrack, PredictionMessage),
    /// One QP was solved, or failed.
    Solved(DmpcSolve),
    /// From now the track misses the task's 4D goal, and why (said once per task and reason).
    Unmet(Unmet),
}

/// A track meets a 4D goal within the arrival tolerance the metrics use.
const MEETS_M: f64 = 0.01;
const MEETS_MPS: f64 = 0.01;

/// One DMPC period's QP, as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DmpcSolve {
    pub t: f64,
    /// Interior-point iterations (0 when the QP failed and the braking fallback flew).
    pub iterations: u32,
    /// The QP was solved (false: the braking fallback flew).
    pub ok: bool,
    /// The separation slacks had to be released to make it feasible.
    pub relaxed: bool,
    /// Distance from the last predicted position to the goal, m.
    pub cost: f64,
}

/// One UAV's DMPC planner.
#[derive(Debug, Clone)]
pub struct DmpcCore {
    id: u32,
    cfg: DmpcConfig,
    r_comm: f64,
    goals: Vec<Goal>,
    task: usize,
    /// The sensed position and velocity.
    state: Option<(DVec3, DVec3)>,
    target: Option<TargetSeen>,
    neighbours: BTreeMap<u32, PredictionMessage>,
    /// The bodies the sensor sees, and how they are predicted.
    bodies: Bodies,
    body_model: BodyModel,
    points: Vec<DVec3>,
    solids: Vec<Solid>,
    next_solve: f64,
    u_prev: DVec3,
    previous: Option<Vec<DVec3>>,
    /// The track being flown: its state now, corrected towards the measurement, starts the QP.
    flying: Option<DmpcTrack>,
    /// The last miss said, so that it is said once.
    unmet: Option<(usize, UnmetReason)>,
    /// Track the timed reference (MATH.md 10) instead of the goal position.
    timed: bool,
    /// Where the timed reference finds routes round the buildings (`routed`).
    guide: Option<Guide>,
    /// The route timed to the current task's goal, once searched.
    route_ref: Option<RouteRef>,
}

/// What the timed reference needs to follow a route: the map and the tau-G planner's limits.
#[derive(Debug, Clone)]
struct Guide {
    map: route::Map,
    limits: route::Limits,
}

/// A task's route timed to its goal: the knots (the route's nodes as timed, the goal last) and
/// the tau-G segments between them; empty when the straight line is clear.
#[derive(Debug, Clone)]
struct RouteRef {
    task: usize,
    goal: GoalState,
    knots: Vec<GoalState>,
    segments: Vec<Trajectory>,
}

impl DmpcCore {
    pub fn new(id: u32, cfg: DmpcConfig, r_comm: f64, goals: Vec<Goal>, solids: Vec<Solid>, bodies: BodyModel) -> Self {
        DmpcCore {
            id,
            cfg,
            r_comm,
            goals,
            task: 0,
            state: None,
            target: None,
            neighbours: BTreeMap::new(),
            bodies: Bodies::default(),
            body_model: bodies,
            points: Vec::new(),
            solids,
            next_solve: f64::NEG_INFINITY,
            u_prev: DVec3::ZERO,
            previous: None,
            flying: None,
            unmet: None,
            timed: false,
            guide: None,
            route_ref: None,
        }
    }

    /// The timed reference follows a route round the known buildings (grown by `clearance`,
    /// under `ceiling`), timed along it within `limits` as the tau-G planner times its own:
    /// the straight quintic would run through them (the comparison would not be fair).
    pub fn routed(mut self, limits: route::Limits, clearance: f64, ceiling: Option<f64>) -> Self {
        let prisms = crate::obstacle::route_prisms(&self.solids);
        if !prisms.is_empty() {
            let c = route::Clearance { clearance, pad: route::PAD, ceiling, lane: 2.0 * clearance };
            self.guide = Some(Guide { map: route::Map::new(&prisms, c), limits });
        }
        self
    }

    /// The route timed to `g` from (`p`, `v`) at `t` for the current task, searched once per task
    /// and goal; None when there is no map or no route.
    fn route_ref(&mut self, t: f64, p: DVec3, v: DVec3, g: GoalState) -> Option<&RouteRef> {
        let guide = self.guide.as_ref()?;
        let fresh = self.route_ref.as_ref().is_none_or(|r| r.task != self.task || r.goal != g);
        if fresh {
            let arrival = |g: GoalState| route::Arrival { time: g.time, p: g.p, v: g.v };
            let state = |a: route::Arrival| GoalState { time: a.time, p: a.p, v: a.v };
            let field = Obstacles::new(&[], &self.solids);
            let keeps_clear = |x: &Trajectory| {
                (0..=16).all(|i| field.distance(x.state(x.t_start() + x.duration() * i as f64 / 16.0).p, 1.0) > 0.0)
            };
            let (knots, segments) = match guide.map.route(p, g.p) {
                Ok(r) if !r.is_direct() => {
                    // The chain starts with the velocity along the first leg only: a sensed
                    // velocity of a few cm/s across it (noise, a gust) asks the chain's first
                    // segment to reverse an axis it barely moves on, which takes it a minute
                    // (urban in light wind: first knot at t = 100 s for a 40 s goal). The
                    // quintic to the first knot takes the velocity as it is.
                    let lead = r.points.get(1).map_or(DVec3::ZERO, |&n| (n - p).normalize_or_zero());
                    let v = lead * v.dot(lead).max(0.0);
                    let chain = match route::chain(&r.points, t, v, arrival(g), &guide.limits, keeps_clear) {
                        Err(route::ChainError::TooLate { least, .. }) => {
                            // At its fastest, late: along the route rather than through a block.
                            let late = GoalState { time: t + least * 1.05 + 0.5, ..g };
                            route::chain(&r.points, t, v, arrival(late), &guide.limits, keeps_clear)
                        }
                        c => c,
                    };
                    match chain {
                        Ok(c) => {
                            let mut knots = vec![state(c.node)];
                            for x in &c.tail {
                                let end = x.t_start() + x.duration();
                                let st = x.state(end);
                                knots.push(GoalState { time: end, p: st.p, v: st.v });
                            }
                            (knots, c.tail)
                        }
                        Err(_) => (Vec::new(), Vec::new()),
                    }
                }
                _ => (Vec::new(), Vec::new()),
            };
            self.route_ref = Some(RouteRef { task: self.task, goal: g, knots, segments });
        }
        self.route_ref.as_ref().filter(|r| !r.knots.is_empty())
    }

    /// The timed variant (MATH.md 10): arrival times and velocities tracked.
    pub fn timed(mut self) -> Self {
        self.timed = true;
        self
    }

    /// The current task's 4D goal when its arrival time is still ahead, at `t`.
    fn arrival(&self, t: f64) -> Option<GoalState> {
        let goal = self.goals.get(self.task)?;
        let g = goal.state_at(self.task, self.target, t, self.cfg.np as f64 * self.cfg.h)?;
        let ahead = match *goal {
            Goal::Fixed { time, .. } => time > t + 1e-6,
            Goal::Moving { arrive, .. } => arrive > t + 1e-6,
        };
        (ahead && g.time - t > 1e-6).then_some(g)
    }

    /// Whether a solution rides its limits (within 1 %): an input at a_max (or climbing at
    /// a_climb) or a velocity at v_max.
    fn at_limits(&self, inputs: &[DVec3], velocities: &[DVec3]) -> bool {
        let near = |x: f64, limit: f64| x >= 0.99 * limit;
        inputs.iter().any(|u| near(u.length(), self.cfg.a_max) || near(-u.z, self.cfg.a_climb))
            || velocities.iter().any(|v| near(v.length(), self.cfg.v_max))
    }

    /// The timed reference at this period's steps, from (`p`, `v`) at `t`; None until the goal
    /// is known.
    fn reference(&mut self, t: f64, p: DVec3, v: DVec3) -> Option<Vec<RefPoint>> {
        let (h, np) = (self.cfg.h, self.cfg.np);
        let goal = *self.goals.get(self.task)?;
        let g = goal.state_at(self.task, self.target, t, np as f64 * h)?;
        let arriving = self.arrival(t).is_some();
        let u_prev = self.u_prev;
        // Along a route: a quintic from now to the next knot ahead (so the reference corrects
        // towards where the route is), then the route's own segments.
        let routed = match goal {
            Goal::Fixed { .. } if arriving => self.route_ref(t, p, v, g).cloned(),
            _ => None,
        };
        if let Some(r) = routed {
            let next = r.knots.iter().position(|k| k.time > t + 1e-6)?;
            let knot = r.knots[next];
            let end = r.knots.last().copied().unwrap_or(g);
            return Some(
                (1..=np)
                    .map(|k| {
                        let s = t + k as f64 * h;
                        let (rp, rv) = if s <= knot.time {
                            quintic(p, v, u_prev, knot.p, knot.v, knot.time - t, s - t)
                        } else if s <= end.time {
                            let seg = r.segments.iter().find(|x| s <= x.t_start() + x.duration() + 1e-9);
                            seg.map_or((end.p, end.v), |x| {
                                let st = x.state(s);
                                (st.p, st.v)
                            })
                        } else {
                            (end.p + end.v * (s - end.time), end.v)
                        };
                        RefPoint { p: rp, v: rv, pin: (s - end.time).abs() < 1e-6 }
                    })
                    .collect(),
            );
        }
        let span = g.time - t;
        Some(
            (1..=np)
                .map(|k| {
                    let s = t + k as f64 * h;
                    if arriving && s <= g.time + 1e-9 {
                        let (rp, rv) = quintic(p, v, u_prev, g.p, g.v, span, s - t);
                        RefPoint { p: rp, v: rv, pin: (s - g.time).abs() < 1e-6 }
                    } else if arriving {
                        RefPoint { p: g.p + g.v * (s - g.time), v: g.v, pin: false }
                    } else {
                        // Arrived on a moving target (or past a waypoint's time): where it will be.
                        let at = goal.met_at(self.task, self.target, s).unwrap_or(g);
                        RefPoint { p: at.p, v: at.v, pin: false }
                    }
                })
                .collect(),
        )
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    pub fn observe_state(&mut self, p: DVec3, v: DVec3) {
        self.state = Some((p, v));
    }

    pub fn observe_target(&mut self, seen: TargetSeen) {
        self.target = Some(seen);
    }

    /// The bodies the distance sensor sees now, at `t` (the DRHO core's sensor, the same model).
    pub fn observe_bodies(&mut self, t: f64, bodies: &[BodySeen]) {
        self.bodies.observe(t, bodies, &self.body_model);
    }

    pub fn observe_obstacles(&mut self, points: &[DVec3]) {
        self.points.clear();
        self.points.extend_from_slice(points);
    }

    /// A neighbour's prediction; false when the sender was beyond R_c (ignored).
    pub fn observe_neighbour(&mut self, msg: &PredictionMessage) -> bool {
        if msg.id == self.id {
            return true;
        }
        if let Some((p, _)) = self.state
            && p.distance(DVec3::from_array(msg.position)) > self.r_comm
        {
            return false;
        }
        // A radio can reorder: an older prediction than the one held is not taken.
        if self.neighbours.get(&msg.id).is_none_or(|held| held.t <= msg.t) {
            self.neighbours.insert(msg.id, msg.clone());
        }
        true
    }

    fn goal(&self, t: f64) -> Option<DVec3> {
        let horizon = self.cfg.np as f64 * self.cfg.h;
        self.goals.get(self.task)?.state_at(self.task, self.target, t, horizon).map(|g| g.p)
    }

    /// A neighbour's predicted position at absolute time `t`, interpolated (extrapolated at the ends).
    fn predicted(msg: &PredictionMessage, t: f64) -> DVec3 {
        let pts: Vec<DVec3> =
            std::iter::once(msg.position).chain(msg.positions.iter().copied()).map(DVec3::from_array).collect();
        let x = ((t - msg.t) / msg.h).max(0.0);
        let i = (x.floor() as usize).min(pts.len() - 2);
        let f = x - i as f64;
        pts[i] + (pts[i + 1] - pts[i]) * f
    }

    pub fn tick(&mut self, t: f64) -> Vec<DmpcAction> {
        let mut out = Vec::new();
        let Some((sensed_p, sensed_v)) = self.state else { return out };
        while self.task < self.goals.len() && t >= self.goals[self.task].end_time() - 1e-9 {
            // A DMPC waypoint is done at its time too: the next goal takes over.
            self.task += 1;
        }
        if t < self.next_solve - 1e-9 {
            return out;
        }
        self.next_solve = t + self.cfg.h;
        // A fixed-gain observer: the flown track's state now, moved a fraction of the way to the
        // measurement. Re-solving from the raw measurement feeds sensor noise into every input
        // (and, at a thrust-to-weight ratio of 1.35, sinks the track: downward corrections are
        // flown, upward ones saturate); from the prediction alone it ignores the vehicle's lag.
        let (p, v) = match &self.flying {
            Some(f) => match f.state(t) {
                (fp, fv, _) if fp.distance(sensed_p) <= self.cfg.tracking_bound => {
                    let k = self.cfg.measurement_gain;
                    (fp + (sensed_p - fp) * k, fv + (sensed_v - fv) * k)
                }
                _ => (sensed_p, sensed_v),
            },
            None => (sensed_p, sensed_v),
        };
        self.neighbours.retain(|_, m| t - m.t <= 2.0);
        let goal = match self.goal(t) {
            Some(g) => g,
            None => p,
        };
        let steps: Vec<f64> = (1..=self.cfg.np).map(|k| t + k as f64 * self.cfg.h).collect();
        let mut nbs: Vec<Vec<DVec3>> =
            self.neighbours.values().map(|m| steps.iter().map(|&s| Self::predicted(m, s)).collect()).collect();
        let mut margins = vec![0.0; nbs.len()];
        // Bodies no neighbour's prediction accounts for: predicted at constant velocity, kept
        // apart by their radius grown to the horizon's end.
        let known: Vec<Neighbour> = self
            .neighbours
            .values()
            .filter_map(|m| {
                let here = DVec3::from_array(m.position);
                constant_velocity(m.t, here, (Self::predicted(m, m.t + m.h) - here) / m.h, 10.0)
                    .map(|pl| Neighbour::new(m.id, pl, 1.0))
            })
            .collect();
        for b in self.bodies.moving_obstacles(t, &known, &[], &self.body_model) {
            nbs.push(steps.iter().map(|&s| b.plan.state(s).p).collect());
            margins.push(b.inflation.at(t + self.cfg.np as f64 * self.cfg.h));
        }
        let reference = if self.timed { self.reference(t, p, v) } else { None };
        let problem = DmpcProblem {
            p0: p,
            v0: v,
            u_prev: self.u_prev,
            goal,
            reference: reference.as_deref(),
            previous: self.previous.as_deref(),
            neighbours: &nbs,
            margins: &margins,
            points: &self.points,
            solids: &self.solids,
            cfg: &self.cfg,
        };
        let (solution, ok) = match problem.solve() {
            Ok(s) => (s, true),
            Err(_) => {
                // The fallback: brake at the limit towards rest.
                let u = (-v / self.cfg.h).clamp(DVec3::splat(-self.cfg.a_max), DVec3::splat(self.cfg.a_max));
                let track = DmpcTrack {
                    t0: t,
                    h: self.cfg.h,
                    p0: p.to_array(),
                    v0: v.to_array(),
                    inputs: vec![u.to_array()],
                    steps: self.cfg.np,
                };
                let braking = DmpcSolution {
                    inputs: vec![u; self.cfg.nc],
                    positions: steps.iter().map(|&s| track.state(s).0).collect(),
                    velocities: steps.iter().map(|&s| track.state(s).1).collect(),
                    constraints: 0,
                    blocked_by: None,
                    relaxed: false,
                    iterations: 0,
                };
                (braking, false)
            }
        };
        let DmpcSolution { inputs, positions, velocities, iterations, relaxed, blocked_by, .. } = solution;
        self.u_prev = inputs[0];
        let mut shifted = positions[1..].to_vec();
        shifted.push(positions[self.cfg.np - 1] + velocities[self.cfg.np - 1] * self.cfg.h);
        self.previous = Some(shifted);
        let cost = positions.last().map_or(0.0, |e| e.distance(goal));
        out.push(DmpcAction::Solved(DmpcSolve { t, iterations, ok, relaxed, cost }));
        let track = DmpcTrack {
            t0: t,
            h: self.cfg.h,
            p0: p.to_array(),
            v0: v.to_array(),
            inputs: inputs.iter().map(|u| u.to_array()).collect(),
            steps: self.cfg.np,
        };
        let msg = PredictionMessage {
            id: self.id,
            t,
            h: self.cfg.h,
            position: p.to_array(),
            positions: positions.iter().map(|q| q.to_array()).collect(),
        };
        if let Some(g) = self.arrival(t)
            && g.time <= t + self.cfg.h + 1e-9
        {
            // The arrival is within this period (earlier predictions still converge): does the
            // track meet it, and if not, why.
            let (ap, av, _) = track.state(g.time);
            if ap.distance(g.p) > MEETS_M || av.distance(g.v) > MEETS_MPS {
                let n_heard = self.neighbours.len();
                let heard: Vec<u32> = self.neighbours.keys().copied().collect();
                let reason = match blocked_by {
                    _ if !self.timed => UnmetReason::Untimed,
                    _ if !ok => UnmetReason::NoPlan,
                    Some(Blocker::Obstacle) => UnmetReason::InTheWay(Party::Obstacle),
                    Some(Blocker::Neighbour(j)) if j < n_heard => UnmetReason::InTheWay(Party::Neighbour(heard[j])),
                    Some(Blocker::Neighbour(_)) => UnmetReason::InTheWay(Party::Body),
                    None if self.at_limits(&inputs, &velocities) => UnmetReason::Limits,
                    None => UnmetReason::Soft,
                };
                if self.unmet != Some((self.task, reason)) {
                    self.unmet = Some((self.task, reason));
                    out.push(DmpcAction::Unmet(Unmet { task: self.task, t, reason, at: p.to_array() }));
                }
            } else {
                self.unmet = None;
            }
        }
        self.flying = Some(track.clone());
        out.push(DmpcAction::Fly(track, msg));
        out
    }
}

/// The minimum-jerk segment from (p0, v0, a0) to (p1, v1, 0) over `d` seconds, at `tau`: position
/// and velocity, per axis in closed form.
fn quintic(p0: DVec3, v0: DVec3, a0: DVec3, p1: DVec3, v1: DVec3, d: f64, tau: f64) -> (DVec3, DVec3) {
    let (d2, d3) = (d * d, d * d * d);
    let c2 = a0 * 0.5;
    let c3 = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * d - 3.0 * a0 * d2) / (2.0 * d3);
    let c4 = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * d + 3.0 * a0 * d2) / (2.0 * d3 * d);
    let c5 = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * d - a0 * d2) / (2.0 * d3 * d2);
    let x = tau;
    let p = p0 + v0 * x + c2 * x * x + c3 * x.powi(3) + c4 * x.powi(4) + c5 * x.powi(5);
    let v = v0 + c2 * (2.0 * x) + c3 * (3.0 * x * x) + c4 * (4.0 * x.powi(3)) + c5 * (5.0 * x.powi(4));
    (p, v)
}
