//! The lockstep schedule both runners keep: sense, tick every UAV, apply, advance the physics.
//!
//! Every `1 / sense_rate` s each UAV gets what it senses and the plans
//! published at the previous instant, then ticks; the plan it publishes flies
//! at once and reaches the others at the next instant. The in-process runner
//! ticks DRHO cores with plain calls; `world-sim` sends the same inputs over
//! Zenoh and waits for every live agent's outcome. Either way the world sees
//! the same sequence, which is why their metrics agree.

use planner::{DmpcTrack, Plan};
use scenario::Mission;
use vehicle::Reference;

use crate::brain::PlannerKind;
use crate::metrics::{Messages, Metrics, SolveSample};
use crate::record::Recorder;
use crate::runner::{Progress, RunOptions, RunResult};
use crate::world::{Sensed, World, WorldError};

/// What one UAV's tick produced, as the world needs it.
#[derive(Debug, Clone, Default)]
pub struct TickOutcome {
    /// The plan to fly from now on, when it published one.
    pub plan: Option<Plan>,
    /// The DMPC baseline's track instead of a plan.
    pub dmpc: Option<DmpcTrack>,
    pub solves: Vec<SolveSample>,
    pub unresolved: u64,
    /// Message counters of this tick (added to the run's).
    pub messages: Messages,
}

/// A mission being flown in lockstep.
#[derive(Debug)]
pub struct Lockstep {
    world: World,
    recorder: Recorder,
    solves: Vec<SolveSample>,
    replans: Vec<u64>,
    messages: Messages,
    unresolved: u64,
    end_step: u64,
    sense_every: u64,
    seed: u64,
    opts: RunOptions,
    failed: Vec<Option<f64>>,
}

impl Lockstep {
    pub fn new(mission: Mission, opts: RunOptions) -> Result<Lockstep, WorldError> {
        let seed = opts.seed.unwrap_or(mission.config.mission.seed);
        let end = opts.until.unwrap_or(mission.end_time).min(mission.end_time);
        let world = World::new(mission, opts.uavs)?;
        let end_step = (end / world.dt()).round() as u64;
        let sense_every = ((1.0 / world.mission().config.physics.sense_rate) / world.dt()).round().max(1.0) as u64;
        let recorder = Recorder::new(&world);
        let n = world.len();
        Ok(Lockstep {
            world,
            recorder,
            solves: Vec::new(),
            replans: vec![0; n],
            messages: Messages::default(),
            unresolved: 0,
            end_step,
            sense_every,
            seed,
            opts,
            failed: vec![None; n],
        })
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The index of the current sensing instant.
    pub fn instant(&self) -> u64 {
        self.world.steps() / self.sense_every
    }

    pub fn time(&self) -> f64 {
        self.world.time()
    }

    pub fn end_time(&self) -> f64 {
        self.end_step as f64 * self.world.dt()
    }

    /// What UAV `i` senses now; vehicles whose agent failed are seen as obstacle points.
    pub fn sense(&self, i: usize) -> Sensed {
        let mut s = self.world.sense(i);
        let range = self.world.mission().config.params.r_view;
        for (j, failed) in self.failed.iter().enumerate() {
            if j != i && failed.is_some() {
                let p = self.world.vehicle(j).state().p;
                if p.distance(s.p) <= range {
                    s.points.push(p);
                }
            }
        }
        s
    }

    /// Takes UAV `i`'s tick outcome.
    pub fn apply(&mut self, i: usize, outcome: TickOutcome) {
        if self.failed[i].is_none() {
            if let Some(plan) = outcome.plan {
                self.world.set_plan(i, plan);
            }
            if let Some(track) = outcome.dmpc {
                self.world.set_dmpc(i, track);
            }
        }
        self.replans[i] += outcome.solves.len() as u64;
        self.solves.extend(outcome.solves);
        self.unresolved += outcome.unresolved;
        let m = &mut self.messages;
        m.sent += outcome.messages.sent;
        m.received += outcome.messages.received;
        m.out_of_range += outcome.messages.out_of_range;
        m.malformed += outcome.messages.malformed;
    }

    /// UAV `i`'s agent is gone: its vehicle holds where it is (the failsafe), others sense it.
    pub fn fail(&mut self, i: usize) {
        if self.failed[i].is_some() {
            return;
        }
        let t = self.world.time();
        self.failed[i] = Some(t);
        let here = self.world.vehicle(i).state().p;
        self.world.hold(i, Reference::hover(here));
    }

    /// Whether UAV `i`'s agent failed, and when.
    pub fn failed(&self, i: usize) -> Option<f64> {
        self.failed[i]
    }

    /// Counts messages seen by the world itself (e.g. garbage on its keys).
    pub fn count_malformed(&mut self, n: u64) {
        self.messages.malformed += n;
    }

    pub fn progress(&self) -> Progress {
        Progress {
            t: self.world.time(),
            end: self.end_time(),
            replans: self.replans.iter().sum(),
            min_separation: self.recorder.min_separation,
        }
    }

    /// Whether this instant is the mission's last (no physics follows it).
    pub fn is_last_instant(&self) -> bool {
        self.world.steps() + self.sense_every > self.end_step
    }

    /// Records the instant, then runs the physics to the next instant. False at the mission's end.
    pub fn advance(&mut self) -> bool {
        self.recorder.sample(&self.world, self.sense_every as f64 * self.world.dt());
        if self.world.steps() >= self.end_step {
            return false;
        }
        loop {
            self.world.step();
            self.recorder.after_step(&self.world);
            if self.world.steps().is_multiple_of(self.sense_every) {
                return true;
            }
            if self.world.steps() >= self.end_step {
                return false;
            }
        }
    }

    /// The run's results; `planner` names who flew it in the metrics.
    pub fn finish(self, mode: &str, planner: PlannerKind, wall_time_s: f64) -> RunResult {
        let mut metrics = Metrics::build(
            &self.world,
            &self.recorder,
            &self.solves,
            &self.replans,
            self.messages,
            self.unresolved,
            self.seed,
            self.opts,
            wall_time_s,
        );
        metrics.mode = mode.to_string();
        metrics.planner = planner.label().to_string();
        if planner == PlannerKind::Dmpc {
            metrics.solver = "clarabel-qp".to_string();
        }
        RunResult { metrics, recorder: self.recorder, solves: self.solves }
    }
}
