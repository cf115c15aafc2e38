//! What a viewer shows of a run: the map once, one frame per recorded instant, and the snapshot a
//! view draws (the live page, replay, the MCAP recording all read these types).
//!
//! Positions are the mission's (x north, y east, z down, m) as `f32` rounded to the centimetre:
//! a view needs no more, and frames stay small enough to record every instant.

use std::collections::{BTreeMap, VecDeque};

use planner::{Party, Reason, UnmetReason};
use scenario::BuildingSpec;
use serde::{Deserialize, Serialize};

/// A position or a velocity, rounded to 0.01.
pub type P3 = [f32; 3];

/// Rounds to the centimetre (what every frame stores).
pub fn p3(v: [f64; 3]) -> P3 {
    v.map(cm)
}

/// One value rounded to 0.01.
pub fn cm(x: f64) -> f32 {
    ((x * 100.0).round() / 100.0) as f32
}

/// What does not change during a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneMap {
    pub mission: String,
    pub r_safe: f32,
    pub r_collision: f32,
    /// The radio's range (`[comm] range`, default R_c).
    pub r_comm: f32,
    pub buildings: Vec<BuildingSpec>,
    /// Every flying UAV's start and the goal of each of its tasks.
    pub uavs: Vec<UavMap>,
    /// The mission's end, s.
    pub end: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UavMap {
    pub id: u32,
    pub start: P3,
    /// Each task's goal where it is fixed (a waypoint), with its arrival time.
    pub goals: Vec<Goal>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub p: P3,
    pub t: f64,
}

/// One instant of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    pub t: f64,
    pub uavs: Vec<UavFrame>,
    /// Intruders and moving targets.
    pub bodies: Vec<BodyFrame>,
    /// Plans that started flying since the previous frame (a view keeps the newest per UAV).
    pub plans: Vec<PlanLine>,
    /// Pairs within radio range (a < b): who can hear whom. Taken every [`LINKS_EVERY`] s
    /// (None in between: the last still stands), as there are up to N^2 / 2 of them.
    pub links: Option<Vec<[u32; 2]>>,
    /// Conflicts the planners reported unresolved since the previous frame.
    pub conflicts: Vec<ConflictMark>,
    /// Pairs closer than the collision radius now.
    pub collisions: Vec<[u32; 2]>,
    pub events: Vec<Event>,
}

/// What a UAV is doing at an instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UavState {
    /// Hovering at its start, no plan yet.
    Waiting,
    /// Flying its plan.
    Flying,
    /// It replanned this instant.
    Replanning,
    /// Its plan has a conflict no plan within the limits avoided.
    Conflict,
    /// Its agent is gone: the vehicle holds where it is.
    Holding,
    /// Past its last arrival.
    Arrived,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UavFrame {
    pub id: u32,
    pub p: P3,
    pub v: P3,
    pub state: UavState,
    /// The distance to the closest other UAV, m.
    pub closest: Option<f32>,
    /// Distance from the vehicle to where its plan says it should be, m.
    pub tracking_error: f32,
    /// The next arrival time still ahead, s.
    pub next_arrival: Option<f64>,
}

impl UavFrame {
    pub fn speed(&self) -> f32 {
        self.v.iter().map(|x| x * x).sum::<f32>().sqrt()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    Intruder,
    Target,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyFrame {
    pub id: String,
    pub kind: BodyKind,
    pub p: P3,
    /// Its body's radius (0 for a target).
    pub radius: f32,
}

/// A UAV's plan from the instant it started flying to its end, sampled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanLine {
    pub uav: u32,
    pub t: f64,
    pub points: Vec<P3>,
}

/// A predicted conflict no plan avoided: where the UAV's plan is at the predicted instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConflictMark {
    pub uav: u32,
    pub with: Party,
    /// The predicted instant, s.
    pub t: f64,
    pub at: P3,
    /// The certified lower bound on the distance, m.
    pub distance: f32,
}

impl ConflictMark {
    /// Whether a view still shows it at `t` (until a little after its predicted instant).
    pub fn open_at(&self, t: f64) -> bool {
        self.t + CONFLICT_LINGER >= t
    }
}

/// Something that happened at a frame's instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    Replanned { uav: u32, reason: Reason },
    Unresolved { uav: u32, with: Party, distance: f32 },
    Arrived { uav: u32, task: usize, position_error: f32, velocity_error: f32 },
    Unmet { uav: u32, task: usize, reason: UnmetReason },
    Lost { uav: u32 },
    Rejoined { uav: u32 },
    Collision { a: u32, b: u32 },
}

impl Event {
    pub fn uav(&self) -> u32 {
        match *self {
            Event::Replanned { uav, .. }
            | Event::Unresolved { uav, .. }
            | Event::Arrived { uav, .. }
            | Event::Unmet { uav, .. }
            | Event::Lost { uav }
            | Event::Rejoined { uav } => uav,
            Event::Collision { a, .. } => a,
        }
    }

    /// Whether it is worth a warning (a view shows it in red, the recording logs it as such).
    pub fn is_warning(&self) -> bool {
        matches!(self, Event::Unresolved { .. } | Event::Unmet { .. } | Event::Lost { .. } | Event::Collision { .. })
    }

    /// One line for a log.
    pub fn text(&self) -> String {
        match *self {
            Event::Replanned { uav, reason } => format!("UAV {uav} replanned ({reason:?})"),
            Event::Unresolved { uav, with, distance } => {
                format!("UAV {uav}: unresolved conflict with {with:?}, {distance:.2} m")
            }
            Event::Arrived { uav, task, position_error, velocity_error } => {
                format!("UAV {uav} arrived at task {task}: {position_error:.4} m, {velocity_error:.4} m/s")
            }
            Event::Unmet { uav, task, reason } => format!("UAV {uav} will miss task {task}: {reason:?}"),
            Event::Lost { uav } => format!("UAV {uav}'s agent is gone: holding"),
            Event::Rejoined { uav } => format!("UAV {uav}'s agent is back"),
            Event::Collision { a, b } => format!("UAVs {a} and {b} collided"),
        }
    }
}

/// An event with its instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimedEvent {
    pub t: f64,
    pub event: Event,
}

/// Everything a view draws at one instant: the frame, every UAV's current plan, trails, recent
/// events, the worst so far. Built by [`Scene`] from the frames, live or from a recording alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub frame: Frame,
    /// Each UAV's plan in force.
    pub current_plans: Vec<PlanLine>,
    /// The radio links last taken.
    pub links: Vec<[u32; 2]>,
    /// Each UAV's recent track, oldest first.
    pub trails: Vec<Trail>,
    /// Unresolved conflicts whose predicted instant is still ahead (or just past).
    pub open_conflicts: Vec<ConflictMark>,
    /// The last events, oldest first.
    pub recent: Vec<TimedEvent>,
    pub min_separation: Option<f32>,
    pub collisions: u32,
    /// Frames taken in so far.
    pub frames: u64,
    /// Simulated seconds per wall second, when the producer knows it.
    pub real_time_factor: Option<f32>,
    /// Set when replaying.
    pub replay: Option<ReplayState>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trail {
    pub uav: u32,
    pub points: Vec<P3>,
}

/// Where a replay stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReplayState {
    pub playing: bool,
    pub speed: f32,
    pub start: f64,
    pub end: f64,
}

/// What the live page and replay send over their websocket, in order: the map, then snapshots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ViewMessage {
    Map(SceneMap),
    Snapshot(Box<Snapshot>),
}

/// What the replay page asks of the server.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "snake_case")]
pub enum ViewCommand {
    Play,
    Pause,
    Seek { t: f64 },
    Speed { speed: f32 },
}

/// How often a frame takes the radio links, s.
pub const LINKS_EVERY: f64 = 1.0;
/// How far back a trail reaches, s, and how often it takes a point.
pub const TRAIL_SECONDS: f64 = 30.0;
pub const TRAIL_EVERY: f64 = 0.5;
/// How many events a snapshot carries.
pub const RECENT_EVENTS: usize = 12;
/// How long a conflict mark stays after its predicted instant, s.
const CONFLICT_LINGER: f64 = 2.0;

/// Folds frames into what a view draws.
#[derive(Debug, Clone)]
pub struct Scene {
    plans: BTreeMap<u32, PlanLine>,
    links: Vec<[u32; 2]>,
    trails: BTreeMap<u32, VecDeque<P3>>,
    next_trail: f64,
    conflicts: Vec<ConflictMark>,
    recent: VecDeque<TimedEvent>,
    min_separation: Option<f32>,
    collisions: u32,
    frames: u64,
    last: Option<Frame>,
}

impl Default for Scene {
    fn default() -> Self {
        Scene::new()
    }
}

impl Scene {
    pub fn new() -> Scene {
        Scene {
            plans: BTreeMap::new(),
            links: Vec::new(),
            trails: BTreeMap::new(),
            next_trail: f64::NEG_INFINITY,
            conflicts: Vec::new(),
            recent: VecDeque::new(),
            min_separation: None,
            collisions: 0,
            frames: 0,
            last: None,
        }
    }

    pub fn push(&mut self, frame: Frame) {
        let t = frame.t;
        for plan in &frame.plans {
            self.plans.insert(plan.uav, plan.clone());
        }
        if let Some(links) = &frame.links {
            self.links = links.clone();
        }
        if t >= self.next_trail {
            self.next_trail = t + TRAIL_EVERY;
            let keep = (TRAIL_SECONDS / TRAIL_EVERY) as usize;
            for u in &frame.uavs {
                let trail = self.trails.entry(u.id).or_default();
                trail.push_back(u.p);
                while trail.len() > keep {
                    trail.pop_front();
                }
            }
        }
        self.conflicts.retain(|c| c.open_at(t));
        self.conflicts.extend(frame.conflicts.iter().copied());
        for &event in &frame.events {
            if matches!(event, Event::Collision { .. }) {
                self.collisions += 1;
            }
            self.recent.push_back(TimedEvent { t, event });
            while self.recent.len() > RECENT_EVENTS {
                self.recent.pop_front();
            }
        }
        if let Some(closest) = frame.uavs.iter().filter_map(|u| u.closest).reduce(f32::min) {
            self.min_separation = Some(self.min_separation.map_or(closest, |m| m.min(closest)));
        }
        self.frames += 1;
        self.last = Some(frame);
    }

    /// The time of the last frame taken in.
    pub fn time(&self) -> Option<f64> {
        self.last.as_ref().map(|f| f.t)
    }

    /// What to draw now; None before the first frame.
    pub fn snapshot(&self, real_time_factor: Option<f32>, replay: Option<ReplayState>) -> Option<Snapshot> {
        let frame = self.last.clone()?;
        Some(Snapshot {
            frame,
            current_plans: self.plans.values().cloned().collect(),
            links: self.links.clone(),
            trails: self.trails.iter().map(|(&uav, p)| Trail { uav, points: p.iter().copied().collect() }).collect(),
            open_conflicts: self.conflicts.clone(),
            recent: self.recent.iter().copied().collect(),
            min_separation: self.min_separation,
            collisions: self.collisions,
            frames: self.frames,
            real_time_factor,
            replay,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64, x: f32) -> Frame {
        Frame {
            t,
            uavs: vec![UavFrame {
                id: 1,
                p: [x, 0.0, -10.0],
                v: [3.0, 4.0, 0.0],
                state: UavState::Flying,
                closest: Some(x + 2.0),
                tracking_error: 0.0,
                next_arrival: Some(20.0),
            }],
            bodies: vec![],
            plans: if t == 0.0 {
                vec![PlanLine { uav: 1, t, points: vec![[0.0; 3], [9.0, 0.0, -10.0]] }]
            } else {
                vec![]
            },
            links: None,
            conflicts: vec![],
            collisions: vec![],
            events: vec![Event::Replanned { uav: 1, reason: Reason::Initial }],
        }
    }

    #[test]
    fn a_scene_keeps_the_plan_in_force_a_bounded_trail_and_the_worst_separation() {
        let mut scene = Scene::new();
        assert!(scene.snapshot(None, None).is_none());
        for k in 0..1000 {
            scene.push(frame(k as f64 * 0.1, 5.0 - (k as f32 * 0.001)));
        }
        let s = scene.snapshot(Some(12.0), None).unwrap();
        assert_eq!(s.current_plans.len(), 1, "the plan of t = 0 is still in force");
        assert_eq!(s.trails[0].points.len(), (TRAIL_SECONDS / TRAIL_EVERY) as usize);
        assert_eq!(s.recent.len(), RECENT_EVENTS);
        assert_eq!(s.frames, 1000);
        assert!((s.min_separation.unwrap() - (7.0 - 0.999)).abs() < 1e-4);
        assert_eq!(s.frame.uavs[0].speed(), 5.0);
    }

    #[test]
    fn view_messages_read_back_into_the_same_values() {
        let mut scene = Scene::new();
        scene.push(frame(0.0, 1.0));
        let msg = ViewMessage::Snapshot(Box::new(scene.snapshot(None, None).unwrap()));
        let text = serde_json::to_string(&msg).unwrap();
        assert_eq!(serde_json::from_str::<ViewMessage>(&text).unwrap(), msg);
        let cmd: ViewCommand = serde_json::from_str(r#"{"command":"seek","t":12.5}"#).unwrap();
        assert_eq!(cmd, ViewCommand::Seek { t: 12.5 });
        assert_eq!(p3([1.234567, -0.005, 3.0]), [1.23, -0.01, 3.0]);
    }
}
