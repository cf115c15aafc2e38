//! The DRHO core (MATH.md section 6): one UAV's planner as a state machine, events in, actions out.
//!
//! No I/O and no clock: the owner feeds it what the UAV senses and hears and
//! calls [`Core::tick`] with the simulated time. The same event sequence gives
//! the same actions, which is what makes the in-process runner and the
//! multi-process system agree.
//!
//! Choices (MATH.md leaves them open):
//! - Replans start from the plan's own state at the current time while the
//!   vehicle tracks it within `tracking_error_bound` (the reference stays
//!   continuous); from the sensed state otherwise.
//! - Priority by id: a conflict with a smaller id is this UAV's to resolve at
//!   once; one with a larger id is left to that UAV for one sampling period,
//!   then resolved here too. Only replans of smaller-id neighbours trigger a
//!   replan, so rounds settle instead of ping-ponging.
//! - Within `freeze` s of a fixed arrival only a conflict makes it replan:
//!   a short remaining duration makes any correction violent.
//! - When no solution is conflict-free the candidate with the largest
//!   separation is flown (of: the single-segment solution, the via-point
//!   solution, the plan in force) and an unresolved conflict is reported.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use taug::TrajectoryParams;

use crate::conflict::{Conflict, Party, Window, first_conflict};
use crate::goal::{Goal, GoalState, TargetSeen};
use crate::obstacle::Solid;
use crate::plan::{Plan, PlanError};
use crate::problem::{Evaluation, Neighbour, Problem, Settings, Shape, edge_weight};
use crate::solve::{Solution, penalised, solve};

/// The core's parameters besides the local problem's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoreConfig {
    pub id: u32,
    pub settings: Settings,
    /// Sampling time Ts, s.
    pub ts: f64,
    pub tracking_error_bound: f64,
    /// Moving targets are predicted this far ahead, s.
    pub target_horizon: f64,
    /// No replan (but for conflicts) this close to a fixed arrival, s.
    pub freeze: f64,
    /// Neighbours not heard from for this long are forgotten, s.
    pub neighbour_timeout: f64,
    pub seed: u64,
}

/// A plan as broadcast: who, when, from where, which version, and the segments' 17 numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanMessage {
    pub id: u32,
    /// Increases by one with every replan.
    pub version: u32,
    /// When it was sent, s.
    pub t: f64,
    /// The sender's position when it sent it.
    pub position: [f64; 3],
    pub segments: Vec<TrajectoryParams>,
}

/// Why a replan happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reason {
    Initial,
    TargetChanged,
    Conflict,
    TrackingError,
    NeighbourReplanned,
    TaskChanged,
}

/// What the core asks its owner to do.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Action {
    /// Fly this plan and broadcast it.
    Publish(PlanMessage),
    /// One local problem was solved.
    Solved(SolveReport),
    /// No conflict-free plan was found; the fallback is flown.
    Unresolved(Conflict),
    /// Task `index` ended at `t`.
    TaskDone { index: usize, t: f64 },
}

/// Statistics of one local problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    pub t: f64,
    pub reason: Reason,
    pub shape: Shape,
    pub evaluations: u32,
    pub iterations: u32,
    pub cost: f64,
    pub feasible: bool,
}

/// How a neighbour's message was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Heard {
    Accepted,
    /// The sender was farther than R_c: ignored (and counted by the owner).
    OutOfRange,
    /// Its own id.
    Own,
}

/// The UAV's own state as last sensed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Observed {
    p: DVec3,
    v: DVec3,
}

#[derive(Debug, Clone)]
struct Known {
    plan: Plan,
    position: DVec3,
    heard: f64,
    version: u32,
}

/// One UAV's DRHO planner.
#[derive(Debug, Clone)]
pub struct Core {
    cfg: CoreConfig,
    goals: Vec<Goal>,
    task: usize,
    state: Option<Observed>,
    target: Option<TargetSeen>,
    neighbours: BTreeMap<u32, Known>,
    obstacles: Vec<DVec3>,
    solids: Vec<Solid>,
    plan: Option<Plan>,
    version: u32,
    planned_goal: Option<GoalState>,
    next_sample: f64,
    neighbour_replanned: bool,
    /// Since when a conflict with a larger id has been waiting for that UAV to resolve it.
    deferred_since: Option<f64>,
    solves: u64,
}

impl Core {
    /// A core for these goals, knowing the map `solids` (empty: sensing only, as the paper).
    pub fn new(cfg: CoreConfig, goals: Vec<Goal>, solids: Vec<Solid>) -> Self {
        Core {
            cfg,
            goals,
            task: 0,
            state: None,
            target: None,
            neighbours: BTreeMap::new(),
            obstacles: Vec::new(),
            solids,
            plan: None,
            version: 0,
            planned_goal: None,
            next_sample: f64::NEG_INFINITY,
            neighbour_replanned: false,
            deferred_since: None,
            solves: 0,
        }
    }

    pub fn id(&self) -> u32 {
        self.cfg.id
    }

    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The task being worked on (index into the goals), or `None` when all are done.
    pub fn task(&self) -> Option<usize> {
        (self.task < self.goals.len()).then_some(self.task)
    }

    /// The UAV's own sensed position and velocity.
    pub fn observe_state(&mut self, p: DVec3, v: DVec3) {
        self.state = Some(Observed { p, v });
    }

    /// The current state of the moving target of a task.
    pub fn observe_target(&mut self, seen: TargetSeen) {
        self.target = Some(seen);
    }

    /// The obstacle points the distance sensor reports now.
    pub fn observe_obstacles(&mut self, points: &[DVec3]) {
        self.obstacles.clear();
        self.obstacles.extend_from_slice(points);
    }

    /// A neighbour's broadcast plan; rebuilt exactly from its parameters.
    pub fn observe_neighbour(&mut self, msg: &PlanMessage) -> Result<Heard, PlanError> {
        if msg.id == self.cfg.id {
            return Ok(Heard::Own);
        }
        let sender = DVec3::from_array(msg.position);
        if let Some(me) = self.state
            && me.p.distance(sender) > self.cfg.settings.r_comm
        {
            return Ok(Heard::OutOfRange);
        }
        let plan = Plan::from_params(&msg.segments)?;
        let changed = self.neighbours.get(&msg.id).is_none_or(|k| k.version != msg.version);
        if changed && msg.id < self.cfg.id {
            self.neighbour_replanned = true;
        }
        self.neighbours.insert(msg.id, Known { plan, position: sender, heard: msg.t, version: msg.version });
        Ok(Heard::Accepted)
    }

    /// The goal state and its time at `t` for the current task, if it can be known.
    fn goal(&self, t: f64) -> Option<GoalState> {
        self.goals.get(self.task)?.state_at(self.task, self.target, t, self.cfg.target_horizon)
    }

    fn neighbour_list(&self, t: f64, here: DVec3) -> Vec<Neighbour> {
        let s = &self.cfg.settings;
        self.neighbours
            .iter()
            .filter(|(_, k)| t - k.heard <= self.cfg.neighbour_timeout)
            .map(|(id, k)| Neighbour {
                id: *id,
                plan: k.plan.clone(),
                weight: edge_weight(k.position.distance(here), s.r_safe, s.r_comm).max(0.05),
            })
            .collect()
    }

    /// Advances to time `t`: moves through the tasks, detects conflicts, replans when needed.
    pub fn tick(&mut self, t: f64) -> Vec<Action> {
        let mut actions = Vec::new();
        let Some(Observed { p, v }) = self.state else { return actions };
        self.neighbours.retain(|_, k| t - k.heard <= self.cfg.neighbour_timeout);
        let mut reason = None;
        while self.task < self.goals.len() && t >= self.goals[self.task].end_time() - 1e-9 {
            actions.push(Action::TaskDone { index: self.task, t });
            self.task += 1;
            reason = Some(Reason::TaskChanged);
        }
        let Some(goal) = self.goal(t) else {
            if t >= self.next_sample - 1e-9 {
                self.next_sample = t + self.cfg.ts;
                self.publish(t, p, &mut actions);
            }
            return actions;
        };
        let neighbours = self.neighbour_list(t, p);
        let s = self.cfg.settings;
        let sampling = t >= self.next_sample - 1e-9;
        if sampling {
            self.next_sample = t + self.cfg.ts;
        }
        let fixed_arrival = matches!(self.goals[self.task], Goal::Fixed { .. })
            || matches!(self.goals[self.task], Goal::Moving { arrive, .. } if t < arrive);
        let frozen = fixed_arrival && goal.time - t < self.cfg.freeze;
        // Conflict alarm, at every tick.
        let window = Window { t0: t, length: s.look_ahead, dt: s.sample_dt };
        let conflict = self
            .plan
            .as_ref()
            .and_then(|plan| first_conflict(plan, &neighbours, &self.obstacles, &self.solids, window, s.r_safe));
        let mine = match conflict {
            Some(Conflict { with: Party::Neighbour(j), .. }) if j > self.cfg.id => {
                // Theirs to resolve first; ours if it persists for a sampling period.
                let since = *self.deferred_since.get_or_insert(t);
                t - since >= self.cfg.ts
            }
            Some(_) => true,
            None => {
                self.deferred_since = None;
                false
            }
        };
        if self.plan.is_none() {
            reason = Some(Reason::Initial);
        } else if mine {
            reason = Some(Reason::Conflict);
        } else if reason.is_none() && sampling && !frozen {
            let planned = self.plan.as_ref().map(|pl| pl.state(t));
            if let Some(ps) = planned
                && (ps.p - p).length() > self.cfg.tracking_error_bound
            {
                reason = Some(Reason::TrackingError);
            } else if self.goal_changed(goal) {
                reason = Some(Reason::TargetChanged);
            } else if self.neighbour_replanned {
                reason = Some(Reason::NeighbourReplanned);
            }
        }
        if sampling {
            self.neighbour_replanned = false;
        }
        let replanned = match reason {
            Some(reason) if goal.time - t >= 0.2 => {
                self.replan(t, p, v, goal, reason, &neighbours, &mut actions);
                true
            }
            _ => false,
        };
        // Every sampling instant the plan in force is broadcast again, replanned or not: a
        // neighbour coming into range learns it, and silence means the sender is gone.
        if sampling && !replanned {
            self.publish(t, p, &mut actions);
        }
        actions
    }

    fn publish(&self, t: f64, p: DVec3, actions: &mut Vec<Action>) {
        if let Some(plan) = &self.plan {
            actions.push(Action::Publish(PlanMessage {
                id: self.cfg.id,
                version: self.version,
                t,
                position: p.to_array(),
                segments: plan.params(),
            }));
        }
    }

    fn goal_changed(&self, goal: GoalState) -> bool {
        match self.planned_goal {
            None => true,
            Some(was) => {
                (was.time - goal.time).abs() > 1e-6
                    || (was.p - goal.p).length() > 1e-3
                    || (was.v - goal.v).length() > 1e-3
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn replan(
        &mut self,
        t: f64,
        p: DVec3,
        v: DVec3,
        goal: GoalState,
        reason: Reason,
        neighbours: &[Neighbour],
        actions: &mut Vec<Action>,
    ) {
        let s = self.cfg.settings;
        let (p0, v0) = match self.plan.as_ref().map(|pl| pl.state(t)) {
            Some(ps) if (ps.p - p).length() <= self.cfg.tracking_error_bound => (ps.p, ps.v),
            _ => (p, v),
        };
        let chord = (goal.p - p0).length();
        // Only the solids the plan can reach matter.
        let reach = s.v_max * (goal.time - t).min(s.look_ahead) + chord + s.r_safe;
        let solids: Vec<Solid> = self.solids.iter().copied().filter(|x| x.signed_distance(p0) <= reach).collect();
        let lateral = (0.5 * chord).clamp(5.0, 25.0);
        let problem = Problem {
            t0: t,
            p0,
            v0,
            t_goal: goal.time,
            p_goal: goal.p,
            v_goal: goal.v,
            neighbours,
            obstacles: &self.obstacles,
            solids: &solids,
            settings: &s,
            shape: Shape::Single,
            via_range: DVec3::new(lateral, lateral, 3.0),
        };
        let warm = self.warm_start();
        self.solves += 1;
        let seed = self.cfg.seed ^ (u64::from(self.cfg.id) << 32) ^ self.solves.wrapping_mul(0x9E37_79B9);
        let mut candidates: Vec<(Shape, Solution)> = Vec::new();
        if let Some(sol) = solve(&problem, &warm, seed) {
            candidates.push((Shape::Single, sol));
        }
        let single_ok = candidates.first().is_some_and(|(_, c)| c.evaluation.feasible(&s));
        if !single_ok {
            let via = Problem { shape: Shape::Via, ..problem.clone() };
            let mut x0 = vec![warm[0], warm[1], warm[2], warm[0], warm[1], warm[2], 0.0, 0.0, 0.0];
            // Nudge the via point sideways so a symmetric head-on start is not a saddle.
            x0[7] = if self.cfg.id.is_multiple_of(2) { 1.0 } else { -1.0 };
            if let Some(sol) = solve(&via, &x0, seed ^ 1) {
                candidates.push((Shape::Via, sol));
            }
        }
        let (evaluations, iterations) =
            candidates.iter().fold((0, 0), |(e, i), (_, c)| (e + c.evaluations, i + c.iterations));
        let best = candidates
            .iter()
            .min_by(|a, b| penalised(&problem, &a.1.evaluation).total_cmp(&penalised(&problem, &b.1.evaluation)));
        let Some((shape, best)) = best.cloned() else {
            // No valid plan at all from here (e.g. a degenerate axis and no via solution): keep flying the current one.
            actions.push(Action::Solved(SolveReport {
                t,
                reason,
                shape: Shape::Single,
                evaluations,
                iterations,
                cost: f64::NAN,
                feasible: false,
            }));
            return;
        };
        let mut chosen = (best.plan.clone(), best.evaluation);
        // An infeasible candidate (too fast, too sharp a start, or in conflict) never replaces a
        // current plan to the same goal that the same problem rates better: a solver stopped early
        // would otherwise swap a good plan for a wild one.
        if !best.evaluation.feasible(&s)
            && self.planned_goal == Some(goal)
            && let Some(current) = &self.plan
        {
            let e = problem.evaluate_plan(current);
            if penalised(&problem, &e) < penalised(&problem, &chosen.1) {
                chosen = (current.clone(), e);
            }
        }
        if !chosen.1.conflict_free(&s) {
            // The documented fallback: whichever candidate keeps the most separation. Separation
            // counts up to R_safe, and gains under 5 cm do not outweigh the rest of the cost: a 1 cm
            // PAZ graze is not worth a detour at three times v_max.
            let margin = |e: &Evaluation| e.min_neighbour_distance.min(e.min_obstacle_distance).min(s.r_safe);
            let better = |c: &Evaluation, than: &Evaluation| {
                let gain = margin(c) - margin(than);
                gain > 0.05 || (gain > -0.05 && penalised(&problem, c) < penalised(&problem, than))
            };
            let mut others: Vec<(Plan, Evaluation)> =
                candidates.iter().map(|(_, c)| (c.plan.clone(), c.evaluation)).collect();
            if let Some(current) = &self.plan {
                others.push((current.clone(), problem.evaluate_plan(current)));
            }
            for (plan, e) in others {
                if better(&e, &chosen.1) {
                    chosen = (plan, e);
                }
            }
            let window = Window { t0: t, length: s.look_ahead, dt: s.sample_dt };
            let with = first_conflict(&chosen.0, neighbours, &self.obstacles, &solids, window, s.r_safe);
            if let Some(c) = with {
                actions.push(Action::Unresolved(c));
            }
        }
        actions.push(Action::Solved(SolveReport {
            t,
            reason,
            shape,
            evaluations,
            iterations,
            cost: chosen.1.cost,
            feasible: chosen.1.feasible(&s),
        }));
        self.planned_goal = Some(goal);
        self.deferred_since = None;
        if self.plan.as_ref() != Some(&chosen.0) {
            self.version += 1;
            self.plan = Some(chosen.0);
        }
        self.publish(t, p, actions);
    }

    /// The current plan's couplings, or the middle of the box.
    fn warm_start(&self) -> Vec<f64> {
        match &self.plan {
            Some(plan) => plan.segments()[0].params().k.to_vec(),
            None => vec![0.5 * (self.cfg.settings.k_min + self.cfg.settings.k_max); 3],
        }
    }
}
