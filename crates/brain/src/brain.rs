//! One UAV's planner of either kind: feed it what the UAV senses and heard, step, collect the outcome.

use planner::{Action, Core, DmpcAction, DmpcCore, Heard, PlannerKind, Rebroadcast, SolverKind};
use scenario::Mission;

use crate::clock::Clock;
use crate::outcome::{Broadcast, Fly, Inbound, Outcome, Solve, SolveSample};
use crate::sensed::Sensed;
use crate::setup;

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
            PlannerKind::TauG => {
                let mut core = Core::new(setup::core_config(m, i, solver, seed), setup::goals(m, i), setup::solids(m));
                // The mission starts at t = 0 with every UAV hovering at its start.
                core.preflight(0.0, m.uavs[i].start);
                Brain::Drho(Box::new(core))
            }
            PlannerKind::Dmpc | PlannerKind::DmpcTimed => {
                let core = DmpcCore::new(
                    m.uavs[i].id,
                    setup::dmpc_config(m),
                    m.config.params.r_comm,
                    setup::goals(m, i),
                    setup::solids(m),
                    setup::dmpc_body_model(m),
                );
                let core = if kind == PlannerKind::DmpcTimed {
                    // The timed reference along the same routes, timed within the same limits,
                    // as the tau-G planner flies.
                    let s = setup::settings(m, solver);
                    core.timed().routed(s.route_limits(), s.plan_clearance(), m.config.params.ceiling)
                } else {
                    core
                };
                Brain::Dmpc(Box::new(core))
            }
        }
    }

    /// From now on a tau-G brain reports every local problem it poses (`Outcome::problems`).
    pub fn record_problems(&mut self) {
        if let Brain::Drho(core) = self {
            core.record_problems();
        }
    }

    /// How a tau-G brain broadcasts its plan again on this radio (`Rebroadcast::for_loss`); the
    /// DMPC sends its prediction every period whatever the radio.
    pub fn set_rebroadcast(&mut self, rebroadcast: Rebroadcast) {
        if let Brain::Drho(core) = self {
            core.set_rebroadcast(rebroadcast);
        }
    }

    /// The radio's longest delay, s, for a tau-G brain (`CoreConfig::delay_bound`).
    pub fn set_delay_bound(&mut self, delay_bound: f64) {
        if let Brain::Drho(core) = self {
            core.set_delay_bound(delay_bound);
        }
    }

    pub fn id(&self) -> u32 {
        match self {
            Brain::Drho(c) => c.id(),
            Brain::Dmpc(c) => c.id(),
        }
    }

    /// Feeds the instant's inputs (the inbox in sender order), steps, and returns the outcome.
    /// Solve and tick times come from `clock`'s CPU time.
    pub fn step<B: Inbound>(&mut self, sensed: &Sensed, inbox: &[B], clock: &dyn Clock) -> Outcome {
        let start = clock.cpu();
        let mut out = Outcome::default();
        let id = self.id();
        match self {
            Brain::Drho(core) => {
                core.observe_state(sensed.p, sensed.v);
                if let Some(seen) = sensed.target {
                    core.observe_target(seen);
                }
                core.observe_obstacles(sensed.t, &sensed.points);
                core.observe_bodies(sensed.t, &sensed.bodies);
                for b in inbox {
                    if let Broadcast::Gone { id, t } = *b.broadcast() {
                        core.observe_gone(id, t);
                    }
                    if let Broadcast::Plan(msg) = b.broadcast() {
                        let heard = match b.rebuilt() {
                            Some(rebuilt) => core.observe_shared(msg, rebuilt),
                            None => core.observe_neighbour(msg),
                        };
                        match heard {
                            Ok(Heard::Accepted) => out.messages.received += 1,
                            Ok(Heard::OutOfRange) => out.messages.out_of_range += 1,
                            Ok(Heard::Own | Heard::Old) => {}
                            Err(_) => out.messages.malformed += 1,
                        }
                    }
                }
                let before = clock.cpu();
                let actions = core.tick(sensed.t);
                let wall_ms = (clock.cpu() - before) * 1e3;
                for a in actions {
                    match a {
                        Action::Publish(msg) => {
                            out.messages.sent += 1;
                            out.fly = Some(Fly::Plan(msg));
                        }
                        Action::Solved(report) => {
                            out.solves.push(SolveSample { uav: id, solve: Solve::Drho(report), wall_ms })
                        }
                        Action::Unresolved(u) => out.unresolved.push(u),
                        Action::Unmet(u) => out.unmet.push(u),
                        Action::TaskDone { .. } => {}
                        Action::Problem(p) => out.problems.push(*p),
                        Action::Waits { .. } => out.delay_check.waited += 1,
                        Action::Dropped { .. } => out.delay_check.dropped += 1,
                    }
                }
            }
            Brain::Dmpc(core) => {
                core.observe_state(sensed.p, sensed.v);
                if let Some(seen) = sensed.target {
                    core.observe_target(seen);
                }
                core.observe_obstacles(&sensed.points);
                core.observe_bodies(sensed.t, &sensed.bodies);
                for b in inbox {
                    if let Broadcast::Prediction(msg) = b.broadcast()
                        && msg.id != id
                    {
                        if core.observe_neighbour(msg) {
                            out.messages.received += 1;
                        } else {
                            out.messages.out_of_range += 1;
                        }
                    }
                }
                let before = clock.cpu();
                let actions = core.tick(sensed.t);
                let wall_ms = (clock.cpu() - before) * 1e3;
                for a in actions {
                    match a {
                        DmpcAction::Fly(track, prediction) => {
                            out.messages.sent += 1;
                            out.fly = Some(Fly::Dmpc { track, prediction });
                        }
                        DmpcAction::Solved(s) => {
                            out.solves.push(SolveSample { uav: id, solve: Solve::Dmpc(s), wall_ms })
                        }
                        DmpcAction::Unmet(u) => out.unmet.push(u),
                    }
                }
            }
        }
        out.tick_ms = (clock.cpu() - start) * 1e3;
        out
    }
}
