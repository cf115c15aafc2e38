//! One UAV's planner, whichever it is: feed it what the UAV senses and heard, tick, collect the outcome.
//!
//! The in-process runners and the `agent` program all go through [`Brain::step`],
//! so the same inputs give the same outcome wherever the planner runs.

use planner::{
    Action, Core, DmpcAction, DmpcCore, Heard, PlanMessage, PredictionMessage, Reason, Shape, SolveReport, SolverKind,
};
use scenario::Mission;

use crate::dmpc_runner::dmpc_config;
use crate::lockstep::TickOutcome;
use crate::metrics::SolveSample;
use crate::runner::Clock;
use crate::setup;
use crate::world::Sensed;

/// Which planner the UAVs run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerKind {
    /// Improved tau-G with DRHO (this project's method).
    TauG,
    /// The DMPC baseline.
    Dmpc,
}

impl PlannerKind {
    /// The name in `metrics.json`.
    pub fn label(self) -> &'static str {
        match self {
            PlannerKind::TauG => "taug-drho",
            PlannerKind::Dmpc => "dmpc",
        }
    }
}

/// What a UAV broadcasts to its neighbours.
#[derive(Debug, Clone, PartialEq)]
pub enum Broadcast {
    Plan(PlanMessage),
    Prediction(PredictionMessage),
}

impl Broadcast {
    pub fn sender(&self) -> u32 {
        match self {
            Broadcast::Plan(m) => m.id,
            Broadcast::Prediction(m) => m.id,
        }
    }

    /// The instant it was sent at.
    pub fn t(&self) -> f64 {
        match self {
            Broadcast::Plan(m) => m.t,
            Broadcast::Prediction(m) => m.t,
        }
    }
}

/// One UAV's planner.
#[derive(Debug, Clone)]
pub enum Brain {
    Drho(Box<Core>),
    Dmpc(Box<DmpcCore>),
}

impl Brain {
    /// The planner of UAV `i` (index in the mission).
    pub fn new(kind: PlannerKind, m: &Mission, i: usize, solver: Option<SolverKind>, seed: u64) -> Brain {
        match kind {
            PlannerKind::TauG => Brain::Drho(Box::new(Core::new(
                setup::core_config(m, i, solver, seed),
                setup::goals(m, i),
                setup::solids(m),
            ))),
            PlannerKind::Dmpc => Brain::Dmpc(Box::new(DmpcCore::new(
                m.uavs[i].id,
                dmpc_config(m),
                m.config.params.r_comm,
                setup::goals(m, i),
                setup::solids(m),
            ))),
        }
    }

    pub fn id(&self) -> u32 {
        match self {
            Brain::Drho(c) => c.id(),
            Brain::Dmpc(c) => c.id(),
        }
    }

    /// Feeds the instant's inputs (the inbox in sender order), ticks, and returns the outcome
    /// for the world and what to broadcast. Solve times come from `clock`.
    pub fn step(
        &mut self,
        sensed: &Sensed,
        inbox: &[Broadcast],
        clock: &dyn Clock,
    ) -> (TickOutcome, Option<Broadcast>) {
        let mut out = TickOutcome::default();
        let mut sent = None;
        let id = self.id();
        match self {
            Brain::Drho(core) => {
                core.observe_state(sensed.t, sensed.p, sensed.v);
                if let Some((task, p, v)) = sensed.target {
                    core.observe_target(sensed.t, task, p, v);
                }
                core.observe_obstacles(&sensed.points);
                for b in inbox {
                    if let Broadcast::Plan(msg) = b {
                        match core.observe_neighbour(msg) {
                            Ok(Heard::Accepted) => out.messages.received += 1,
                            Ok(Heard::OutOfRange) => out.messages.out_of_range += 1,
                            Ok(Heard::Own) => {}
                            Err(_) => out.messages.malformed += 1,
                        }
                    }
                }
                let before = clock.now();
                let actions = core.tick(sensed.t);
                let wall_ms = (clock.now() - before) * 1e3;
                for a in actions {
                    match a {
                        Action::Publish(msg) => {
                            out.plan = core.plan().cloned();
                            out.messages.sent += 1;
                            sent = Some(Broadcast::Plan(msg));
                        }
                        Action::Solved(report) => out.solves.push(SolveSample { uav: id, report, wall_ms }),
                        Action::Unresolved(_) => out.unresolved += 1,
                        Action::TaskDone { .. } => {}
                    }
                }
            }
            Brain::Dmpc(core) => {
                core.observe_state(sensed.t, sensed.p, sensed.v);
                if let Some((task, p, v)) = sensed.target {
                    core.observe_target(sensed.t, task, p, v);
                }
                core.observe_obstacles(&sensed.points);
                for b in inbox {
                    if let Broadcast::Prediction(msg) = b
                        && msg.id != id
                    {
                        if core.observe_neighbour(msg) {
                            out.messages.received += 1;
                        } else {
                            out.messages.out_of_range += 1;
                        }
                    }
                }
                let before = clock.now();
                let actions = core.tick(sensed.t);
                let wall_ms = (clock.now() - before) * 1e3;
                for a in actions {
                    match a {
                        DmpcAction::Fly(track, msg) => {
                            out.dmpc = Some(track);
                            out.messages.sent += 1;
                            sent = Some(Broadcast::Prediction(msg));
                        }
                        DmpcAction::Solved { t, iterations, ok, cost, .. } => {
                            // One QP per period: reported in the DRHO report's shape (reason: the period).
                            let report = SolveReport {
                                t,
                                reason: Reason::TargetChanged,
                                shape: Shape::Single,
                                evaluations: iterations,
                                iterations,
                                cost,
                                feasible: ok,
                            };
                            out.solves.push(SolveSample { uav: id, report, wall_ms });
                        }
                    }
                }
            }
        }
        (out, sent)
    }
}
