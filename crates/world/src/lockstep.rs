//! The lockstep schedule every runner keeps: sense, apply each UAV's outcome, advance the physics.
//!
//! Every `1 / sense_rate` s each UAV gets what it senses and the broadcasts
//! its radio heard (`radio.rs`: on the ideal channel, those of the previous
//! instant within range), then steps; the plan it publishes flies at once and
//! goes on the radio. The in-process runner steps the brains with plain calls;
//! `world-sim` sends the same inputs over Zenoh and waits for every live
//! agent's outcome. Either way the world sees the same sequence, which is why
//! their results agree.

use std::sync::Arc;

use brain::{Broadcast, Fly, Outcome, Sensed, Shared};
use glam::DVec3;
use planner::{Plan, PlanError, Rebroadcast};
use rayon::prelude::*;
use results::scene::{Event, Frame, SceneMap};
use results::{FailedAgent, Progress, RunMode};
use scenario::Mission;
use vehicle::Reference;

use crate::metrics::{Tally, build};
use crate::radio::{Listeners, Radio};
use crate::record::Recorder;
use crate::run::{RunOptions, RunResult};
use crate::scene::SceneLog;
use crate::world::{PARALLEL_VEHICLES, World, WorldError};

/// When listeners were taken: the physics step and the count of agents lost and back by then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Roster {
    step: u64,
    changes: u64,
}

/// A mission being flown in lockstep.
#[derive(Debug)]
pub struct Lockstep {
    world: World,
    recorder: Recorder,
    tally: Tally,
    end_step: u64,
    sense_every: u64,
    seed: u64,
    opts: RunOptions,
    failed: Vec<Option<f64>>,
    radio: Radio,
    /// Where the UAVs listen, taken at an instant's first broadcast, with when it was taken.
    listeners: Option<(Roster, Listeners)>,
    /// Counts the agents lost and back: who listens changes with them, not only with the step.
    roster_changes: u64,
    /// What a viewer needs since its last frame, once someone watches.
    scene: Option<SceneLog>,
    /// The physics step last recorded by `run_to`.
    sampled: Option<u64>,
}

impl Lockstep {
    pub fn new(mission: Mission, opts: RunOptions) -> Result<Lockstep, WorldError> {
        let seed = opts.seed.unwrap_or(mission.config.mission.seed);
        let end = opts.until.unwrap_or(mission.end_time).min(mission.end_time);
        let world = World::new(mission, opts.uavs, seed)?;
        let end_step = (end / world.dt()).round() as u64;
        let sense_every = ((1.0 / world.mission().config.physics.sense_rate) / world.dt()).round().max(1.0) as u64;
        let recorder = Recorder::new(&world);
        let n = world.len();
        let m = &world.mission().config;
        let radio = Radio::new(m.comm, m.params.r_comm, seed, world.dt());
        Ok(Lockstep {
            world,
            recorder,
            tally: Tally::new(n),
            end_step,
            sense_every,
            seed,
            opts,
            failed: vec![None; n],
            radio,
            listeners: None,
            roster_changes: 0,
            scene: None,
            sampled: None,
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

    /// What UAV `i` senses now (a vehicle whose agent failed is a body like any other: its plan
    /// is no longer heard, so the others keep clear of it).
    pub fn sense(&self, i: usize) -> Sensed {
        self.world.sense(i)
    }

    /// What every UAV whose agent is live senses now (None for a failed one), in UAV order:
    /// [`Lockstep::sense`] of each, across the threads for a large swarm.
    pub fn sense_all(&self) -> Vec<Option<Sensed>> {
        let one = |i: usize| self.failed[i].is_none().then(|| self.sense(i));
        let n = self.world.len();
        if n >= PARALLEL_VEHICLES { (0..n).into_par_iter().map(one).collect() } else { (0..n).map(one).collect() }
    }

    /// How the tau-G planners must broadcast their plans on this mission's radio: every agent
    /// is told so (`Brain::set_rebroadcast`).
    pub fn rebroadcast(&self) -> Rebroadcast {
        let comm = &self.world.mission().config.comm;
        Rebroadcast::for_radio(comm.loss, comm.hand_over)
    }

    /// The radio's longest delay, s, which every planner is told (`Brain::set_delay_bound`):
    /// `[planner] delay_bound` where the mission sets it, never below `[comm]` delay + jitter
    /// (which a command line's `--delay` may have raised past it); else the simulated radio's
    /// (`Comm::delay_bound`).
    pub fn delay_bound(&self) -> f64 {
        let config = &self.world.mission().config;
        let comm = &config.comm;
        let tick = 1.0 / config.physics.sense_rate;
        config.planner.delay_bound.map_or(comm.delay_bound(tick), |d| d.max(comm.longest_delay()))
    }

    /// What UAV `i`'s radio hears at this instant (take it once per instant, before any
    /// outcome of this instant is applied or after: this instant's broadcasts are not in it).
    pub fn heard(&mut self, i: usize) -> Vec<Arc<Shared>> {
        self.radio.take(self.world.steps(), i)
    }

    /// [`Lockstep::heard`] for every UAV, across the threads.
    pub fn heard_all(&mut self) -> Vec<Vec<Arc<Shared>>> {
        let n = self.world.len();
        self.radio.take_all(self.world.steps(), n, n >= PARALLEL_VEHICLES)
    }

    /// No later instant hears a broadcast sent before this time, s (take it after this
    /// instant's [`Lockstep::heard`]): a network's receivers can let older ones go.
    pub fn heard_since(&self) -> f64 {
        self.radio.oldest_in_flight().map_or(self.time(), |step| step as f64 * self.world.dt())
    }

    /// From now on the lockstep keeps what a viewer needs between frames (`frame`).
    pub fn watch(&mut self) {
        if self.scene.is_none() {
            self.scene = Some(SceneLog::new(self.world.len()));
        }
    }

    /// What does not change during the run, for a viewer.
    pub fn scene_map(&self) -> SceneMap {
        crate::scene::map(&self.world, self.radio_range(), self.end_time())
    }

    fn radio_range(&self) -> f64 {
        let m = &self.world.mission().config;
        m.comm.range_or(m.params.r_comm)
    }

    /// This instant as a viewer sees it, with what happened since the last frame (after `watch`;
    /// take it once every outcome of the instant is applied).
    pub fn frame(&mut self) -> Option<Frame> {
        let r_comm = self.radio_range();
        let scene = self.scene.as_mut()?;
        Some(scene.frame(&self.world, &self.recorder, &self.failed, r_comm))
    }

    fn roster(&self) -> Roster {
        Roster { step: self.world.steps(), changes: self.roster_changes }
    }

    /// Where the UAVs listen now: the kept ones if nothing moved and nobody was lost or came
    /// back since they were taken, else taken afresh. Give them back with `keep_listeners`.
    fn take_listeners(&mut self) -> Listeners {
        let now = self.roster();
        match self.listeners.take() {
            Some((at, l)) if at == now => l,
            _ => self.radio.listeners(self.positions()),
        }
    }

    fn keep_listeners(&mut self, listeners: Listeners) {
        self.listeners = Some((self.roster(), listeners));
    }

    /// Every UAV's true position, None for one whose agent is gone (it does not listen).
    fn positions(&self) -> Vec<Option<DVec3>> {
        (0..self.world.len()).map(|j| self.failed[j].is_none().then(|| self.world.vehicle(j).state().p)).collect()
    }

    /// Takes UAV `i`'s outcome: its new plan or track flies from now on and goes on the radio,
    /// its counters add up. A plan whose parameters do not rebuild is counted as malformed and
    /// returned as the error; the vehicle keeps its previous plan.
    pub fn apply(&mut self, i: usize, outcome: Outcome) -> Result<(), PlanError> {
        let mut rebuilt = Ok(());
        let live = self.failed[i].is_none();
        if live {
            match &outcome.fly {
                Some(Fly::Plan(msg)) => match Plan::from_params(&msg.segments) {
                    Ok(plan) => {
                        self.world.set_plan(i, plan);
                        self.world.release(i);
                    }
                    Err(e) => rebuilt = Err(e),
                },
                Some(Fly::Dmpc { track, .. }) => {
                    self.world.set_dmpc(i, track.clone());
                    self.world.release(i);
                }
                None => {}
            }
            // What flies is what the others hear; a plan that does not rebuild does neither.
            if let (Some(b), Ok(())) = (outcome.broadcast(), &rebuilt) {
                let listeners = self.take_listeners();
                self.radio.send(self.world.steps(), i, &Arc::new(Shared::new(b)), &listeners);
                self.keep_listeners(listeners);
            }
        }
        if rebuilt.is_err() {
            self.tally.messages.malformed += 1;
        }
        if let Some(scene) = &mut self.scene
            && live
        {
            scene.outcome(&self.world, i, &outcome, outcome.fly.is_some() && rebuilt.is_ok());
        }
        let uav = self.world.mission().uavs[i].id;
        self.tally.add(i, uav, Outcome { fly: None, ..outcome });
        rebuilt
    }

    /// UAV `i`'s agent is gone: its vehicle holds where it is (the failsafe), others sense it.
    pub fn fail(&mut self, i: usize) {
        if self.failed[i].is_some() {
            return;
        }
        let t = self.world.time();
        self.failed[i] = Some(t);
        self.roster_changes += 1;
        self.radio.forget(i);
        let gone = Broadcast::Gone { id: self.world.mission().uavs[i].id, t };
        self.radio.gone(self.world.steps(), i, gone, self.world.len());
        self.tally.failed.push(FailedAgent { uav: self.world.mission().uavs[i].id, t_s: t, rejoined_s: None });
        let here = self.world.vehicle(i).state().p;
        self.world.hold(i, Reference::hover(here));
        let uav = self.world.mission().uavs[i].id;
        if let Some(scene) = &mut self.scene {
            scene.event(Event::Lost { uav });
        }
    }

    /// Whether UAV `i`'s agent failed, and when.
    pub fn failed(&self, i: usize) -> Option<f64> {
        self.failed[i]
    }

    /// UAV `i`'s agent is back (restarted with the same id): from its first plan on, the vehicle
    /// flies it instead of holding; until then it holds where it is.
    pub fn rejoin(&mut self, i: usize) {
        if self.failed[i].take().is_some() {
            self.roster_changes += 1;
            let (uav, t) = (self.world.mission().uavs[i].id, self.world.time());
            if let Some(f) = self.tally.failed.iter_mut().rev().find(|f| f.uav == uav) {
                f.rejoined_s = Some(t);
            }
            if let Some(scene) = &mut self.scene {
                scene.event(Event::Rejoined { uav });
            }
        }
    }

    /// Counts messages seen by the world itself (e.g. garbage on its keys).
    pub fn count_malformed(&mut self, n: u64) {
        self.tally.messages.malformed += n;
    }

    /// Counts well-formed messages the world refused (replays, forgeries: see `proto::Gate`).
    pub fn count_rejected(&mut self, rejected: brain::Rejected) {
        self.tally.messages.rejected += rejected;
    }

    pub fn progress(&self) -> Progress {
        let sep = self.recorder.min_separation;
        Progress {
            t: self.world.time(),
            end: self.end_time(),
            replans: self.tally.replans.iter().sum(),
            min_separation: sep.is_finite().then_some(sep),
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
        // With the hand-over, the UAVs that came into range of a sender hear its latest plan at
        // the next instant.
        if self.world.mission().config.comm.hand_over {
            let listeners = self.take_listeners();
            let n = self.world.len();
            self.radio.hand_over(self.world.steps(), &listeners, n >= PARALLEL_VEHICLES);
        }
        // To the next sensing instant, or the end if that comes first.
        let now = self.world.steps();
        let next = (now / self.sense_every + 1) * self.sense_every;
        let flown = self.world.fly(next.min(self.end_step) - now);
        self.recorder.after_steps(self.world.mission(), &flown, self.world.dt());
        next <= self.end_step
    }

    /// Vehicle `i` follows `reference`, given at simulated time `at`, until told otherwise (a
    /// vehicle flown from outside: `world-sim --mavlink`).
    pub fn steer(&mut self, i: usize, reference: Reference, at: f64) {
        self.world.follow(i, reference, at);
    }

    /// Runs the physics to step `to` (the mission's end at most) with no sensing in between, for
    /// vehicles flown from outside; every sensing instant passed is recorded as `advance` records
    /// it. False once the mission's end is reached.
    pub fn run_to(&mut self, to: u64) -> bool {
        let to = to.min(self.end_step);
        loop {
            let now = self.world.steps();
            if (now.is_multiple_of(self.sense_every) || now == self.end_step) && self.sampled != Some(now) {
                self.recorder.sample(&self.world, self.sense_every as f64 * self.world.dt());
                self.sampled = Some(now);
            }
            if now >= to {
                break;
            }
            let next = (now / self.sense_every + 1) * self.sense_every;
            let flown = self.world.fly(next.min(to) - now);
            self.recorder.after_steps(self.world.mission(), &flown, self.world.dt());
        }
        self.world.steps() < self.end_step
    }

    /// The physics step of simulated time `t` (rounded down).
    pub fn step_of(&self, t: f64) -> u64 {
        (t.max(0.0) / self.world.dt()).floor() as u64
    }

    /// The metrics of the run so far, as `finish` would give them now (world-sim writes them
    /// every few simulated seconds, so that a crash loses little).
    pub fn metrics_so_far(&self, mode: RunMode, wall_time_s: f64) -> results::Metrics {
        self.build(mode, wall_time_s)
    }

    fn build(&self, mode: RunMode, wall_time_s: f64) -> results::Metrics {
        let mut m = build(&self.world, &self.recorder, &self.tally, &self.opts, self.seed, mode, wall_time_s);
        m.radio = self.radio.counts();
        m
    }

    /// What the recorder has sampled so far.
    pub fn samples(&self) -> &[results::Sample] {
        &self.recorder.samples
    }

    pub fn finish(self, mode: RunMode, wall_time_s: f64) -> RunResult {
        let metrics = self.build(mode, wall_time_s);
        RunResult { metrics, recorder: self.recorder, solves: self.tally.solves, problems: self.tally.problems }
    }
}
