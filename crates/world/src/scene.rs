//! The run as a viewer sees it: `results::scene` frames built from the world and the outcomes the
//! lockstep applied. Read-only on the mission: taking frames or not changes nothing that flies.

use glam::DVec3;
use results::scene::{
    BodyFrame, BodyKind, ConflictMark, Event, Frame, Goal, LINKS_EVERY, PlanLine, SceneMap, UavFrame, UavMap, UavState,
    cm, p3,
};
use scenario::{BuildingSpec, Task};

use crate::record::Recorder;
use crate::world::World;

/// A plan's line takes a point every this many s, at most [`PLAN_POINTS`] (a receding horizon
/// replanned every instant stays a few points).
const PLAN_STEP: f64 = 0.5;
const PLAN_POINTS: usize = 24;

/// What happened since the last frame, kept only while someone takes frames.
#[derive(Debug, Clone)]
pub(crate) struct SceneLog {
    plans: Vec<PlanLine>,
    conflicts: Vec<ConflictMark>,
    events: Vec<Event>,
    replanned: Vec<bool>,
    /// Until when each UAV's plan holds an unresolved conflict.
    conflict_until: Vec<f64>,
    arrivals_seen: usize,
    colliding: Vec<[u32; 2]>,
    /// When the links are taken next.
    next_links: f64,
    /// The version of each UAV's plan last drawn (a plan is broadcast again unchanged).
    drawn: Vec<Option<u32>>,
}

impl SceneLog {
    pub(crate) fn new(n: usize) -> SceneLog {
        SceneLog {
            plans: Vec::new(),
            conflicts: Vec::new(),
            events: Vec::new(),
            replanned: vec![false; n],
            conflict_until: vec![f64::NEG_INFINITY; n],
            arrivals_seen: 0,
            colliding: Vec::new(),
            next_links: f64::NEG_INFINITY,
            drawn: vec![None; n],
        }
    }

    /// UAV `i` (id `uav`) stepped: what it replanned, flies, could not resolve or will miss.
    pub(crate) fn outcome(&mut self, world: &World, i: usize, outcome: &brain::Outcome, flies: bool) {
        let uav = world.mission().uavs[i].id;
        if let Some(reason) = outcome.solves.iter().find_map(|s| match s.solve {
            brain::Solve::Drho(r) => Some(r.reason),
            brain::Solve::Dmpc(_) => None,
        }) {
            self.replanned[i] = true;
            self.events.push(Event::Replanned { uav, reason });
        }
        let version = match &outcome.fly {
            Some(brain::Fly::Plan(msg)) => Some(msg.version),
            _ => None,
        };
        let new = version.is_none() || version != self.drawn[i];
        if flies
            && new
            && let Some(line) = plan_line(world, i)
        {
            self.drawn[i] = version;
            self.plans.retain(|p| p.uav != uav);
            self.plans.push(line);
        }
        for u in &outcome.unresolved {
            let c = u.conflict;
            let at = p3(world.reference(i, c.t).p.to_array());
            self.conflicts.push(ConflictMark { uav, with: c.with, t: c.t, at, distance: cm(c.distance) });
            self.events.push(Event::Unresolved { uav, with: c.with, distance: cm(c.distance) });
            self.conflict_until[i] = self.conflict_until[i].max(c.t);
        }
        for m in &outcome.unmet {
            self.events.push(Event::Unmet { uav, task: m.task, reason: m.reason });
        }
    }

    pub(crate) fn event(&mut self, event: Event) {
        self.events.push(event);
    }

    /// The frame of this instant; what happened since the last one is handed over.
    pub(crate) fn frame(&mut self, world: &World, recorder: &Recorder, failed: &[Option<f64>], r_comm: f64) -> Frame {
        let (t, n) = (world.time(), world.len());
        let m = world.mission();
        let r_collision = m.config.params.r_collision;
        let ps: Vec<DVec3> = (0..n).map(|i| world.vehicle(i).state().p).collect();
        let mut closest = vec![f64::INFINITY; n];
        let take_links = t >= self.next_links;
        if take_links {
            self.next_links = t + LINKS_EVERY;
        }
        let (mut links, mut colliding) = (Vec::new(), Vec::new());
        for a in 0..n {
            for b in a + 1..n {
                let d = ps[a].distance(ps[b]);
                closest[a] = closest[a].min(d);
                closest[b] = closest[b].min(d);
                let pair = [m.uavs[a].id, m.uavs[b].id];
                if take_links && d <= r_comm {
                    links.push(pair);
                }
                if d < r_collision {
                    colliding.push(pair);
                }
            }
        }
        for pair in &colliding {
            if !self.colliding.contains(pair) {
                self.events.push(Event::Collision { a: pair[0], b: pair[1] });
            }
        }
        self.colliding = colliding.clone();
        for a in &recorder.arrivals[self.arrivals_seen.min(recorder.arrivals.len())..] {
            self.events.push(Event::Arrived {
                uav: a.uav,
                task: a.task,
                position_error: a.position_error as f32,
                velocity_error: a.velocity_error as f32,
            });
        }
        self.arrivals_seen = recorder.arrivals.len();
        let uavs = (0..n)
            .map(|i| {
                let s = world.vehicle(i).state();
                let arrivals = world.arrival_times(i);
                let next_arrival = arrivals.iter().map(|a| a.1).find(|&at| at >= t);
                let last = arrivals.iter().map(|a| a.1).fold(f64::NEG_INFINITY, f64::max);
                let state = if failed[i].is_some() {
                    UavState::Holding
                } else if self.conflict_until[i] >= t {
                    UavState::Conflict
                } else if self.replanned[i] {
                    UavState::Replanning
                } else if world.plan(i).is_none() && world.dmpc(i).is_none() {
                    UavState::Waiting
                } else if t > last {
                    UavState::Arrived
                } else {
                    UavState::Flying
                };
                UavFrame {
                    id: m.uavs[i].id,
                    p: p3(s.p.to_array()),
                    v: p3(s.v.to_array()),
                    state,
                    closest: closest[i].is_finite().then(|| cm(closest[i])),
                    tracking_error: cm(s.p.distance(world.reference(i, t).p)),
                    next_arrival,
                }
            })
            .collect();
        let intruders = m.intruders.iter().map(|x| BodyFrame {
            id: x.id.clone(),
            kind: BodyKind::Intruder,
            p: p3(x.state(t).p.to_array()),
            radius: x.radius as f32,
        });
        let targets = m.targets.iter().map(|x| BodyFrame {
            id: x.id.clone(),
            kind: BodyKind::Target,
            p: p3(x.path.state(t).p.to_array()),
            radius: 0.0,
        });
        self.replanned.iter_mut().for_each(|r| *r = false);
        Frame {
            t,
            uavs,
            bodies: intruders.chain(targets).collect(),
            plans: std::mem::take(&mut self.plans),
            links: take_links.then_some(links),
            conflicts: std::mem::take(&mut self.conflicts),
            collisions: colliding,
            events: std::mem::take(&mut self.events),
        }
    }
}

/// UAV `i`'s path from now to the end of what it flies (its plan, or its DMPC track's horizon).
fn plan_line(world: &World, i: usize) -> Option<PlanLine> {
    let t = world.time();
    let end = match (world.dmpc(i), world.plan(i)) {
        (Some(track), _) => track.t0 + track.h * track.steps as f64,
        (None, Some(plan)) => plan.t_end(),
        (None, None) => return None,
    };
    let end = end.max(t);
    let n = (((end - t) / PLAN_STEP).ceil() as usize + 1).clamp(2, PLAN_POINTS);
    let points = (0..n)
        .map(|k| {
            let s = t + (end - t) * k as f64 / (n - 1) as f64;
            p3(world.reference(i, s).p.to_array())
        })
        .collect();
    Some(PlanLine { uav: world.mission().uavs[i].id, t, points })
}

/// What does not change during the run.
pub(crate) fn map(world: &World, r_comm: f64, end: f64) -> SceneMap {
    let m = world.mission();
    SceneMap {
        mission: m.config.mission.name.clone(),
        r_safe: m.config.params.r_safe as f32,
        r_collision: m.config.params.r_collision as f32,
        r_comm: r_comm as f32,
        buildings: m.buildings.iter().map(|b| b.spec().clone()).collect::<Vec<BuildingSpec>>(),
        uavs: m.uavs[..world.len()]
            .iter()
            .map(|u| UavMap {
                id: u.id,
                start: p3(u.start.to_array()),
                goals: u
                    .tasks
                    .iter()
                    .filter_map(|task| match *task {
                        Task::Waypoint { position, time, .. } => Some(Goal { p: p3(position.to_array()), t: time }),
                        _ => None,
                    })
                    .collect(),
            })
            .collect(),
        end,
    }
}
