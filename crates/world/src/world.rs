//! The world as a value: every vehicle with its flight controller, the leader, the buildings, sensing.

use brain::Sensed;
use glam::DVec3;
use planner::{BodySeen, DmpcTrack, Plan, TargetSeen};
use rayon::prelude::*;
use scenario::{Mission, Task};
use vehicle::{QuadState, Reference, Vehicle};

use crate::disturbance::{Channel, Draw, Weather, believed};
use crate::near::Cells;

/// Why a world cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    #[error("--uavs {asked}: the mission defines only {defined} UAV(s)")]
    TooManyUavs { asked: usize, defined: usize },
    #[error("--uavs must be at least 1")]
    NoUavs,
    #[error("failure of UAV {uav}: no such UAV among the {flying} flying")]
    UnknownFailure { uav: u32, flying: usize },
}

/// Below this horizontal speed (m/s) the sensor's field of view faces north (the vehicle's
/// heading); above it, the direction of flight.
const STILL: f64 = 0.5;

/// Where a sensor looks from: its position, and the bearing its field of view is centred on (rad
/// from north towards east).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub p: DVec3,
    pub bearing: f64,
}

impl View {
    /// From `p`, facing the direction of flight `v` (north while nearly still).
    pub fn flying(p: DVec3, v: DVec3) -> View {
        let bearing = if v.truncate().length() > STILL { v.y.atan2(v.x) } else { 0.0 };
        View { p, bearing }
    }
}

/// From this many vehicles on, they fly between sensing instants across the rayon pool's threads.
pub(crate) const PARALLEL_VEHICLES: usize = 2;

/// A vehicle's position and velocity, NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kin {
    pub p: DVec3,
    pub v: DVec3,
}

/// What every vehicle flew over [`World::fly`]'s steps: after step `first + s`, vehicle `i` was
/// at `kin[s * n + i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Flown {
    pub first: u64,
    pub n: usize,
    pub kin: Vec<Kin>,
}

impl Flown {
    /// Every vehicle after each step, with the step's number.
    pub fn steps(&self) -> impl Iterator<Item = (u64, &[Kin])> {
        (self.first..).zip(self.kin.chunks(self.n.max(1)))
    }
}

/// A reference given from outside the plans (a failsafe's hover, or an autopilot's setpoint),
/// extrapolated from `at` with its own velocity and acceleration (none for a hover).
#[derive(Debug, Clone, Copy)]
struct Held {
    reference: Reference,
    at: f64,
}

/// The longest a setpoint is extrapolated, s: beyond it the vehicle holds its last extrapolation.
const EXTRAPOLATE_MAX: f64 = 0.5;

/// What one vehicle follows, in the order that decides it.
#[derive(Debug, Clone, Copy)]
struct Guide<'a> {
    held: Option<Held>,
    dmpc: Option<&'a DmpcTrack>,
    plan: Option<&'a Plan>,
    start: DVec3,
}

impl<'a> Guide<'a> {
    fn of(
        held: &[Option<Held>],
        dmpc: &'a [Option<DmpcTrack>],
        plans: &'a [Option<Plan>],
        mission: &Mission,
        i: usize,
    ) -> Guide<'a> {
        Guide { held: held[i], dmpc: dmpc[i].as_ref(), plan: plans[i].as_ref(), start: mission.uavs[i].start }
    }

    fn at(&self, t: f64) -> Reference {
        if let Some(Held { reference: r, at }) = self.held {
            let dt = (t - at).clamp(0.0, EXTRAPOLATE_MAX);
            return Reference { p: r.p + r.v * dt + 0.5 * r.a * dt * dt, v: r.v + r.a * dt, ..r };
        }
        if let Some(track) = self.dmpc {
            let (p, v, a) = track.state(t);
            return Reference { p, v, a, yaw: 0.0 };
        }
        match self.plan {
            Some(plan) => {
                let s = plan.state(t);
                Reference { p: s.p, v: s.v, a: s.a, yaw: 0.0 }
            }
            None => Reference::hover(self.start),
        }
    }
}

/// The simulated world.
#[derive(Debug, Clone)]
pub struct World {
    mission: Mission,
    vehicles: Vec<Vehicle>,
    plans: Vec<Option<Plan>>,
    /// What a DMPC agent asked to fly (the baseline), which takes precedence over a plan.
    dmpc: Vec<Option<DmpcTrack>>,
    /// A fixed reference that overrides the plan (the failsafe of a vehicle whose agent is gone).
    held: Vec<Option<Held>>,
    weather: Weather,
    seed: u64,
    step: u64,
    dt: f64,
    /// The vehicles' positions now in cells of R_view, for what each one's sensor sees.
    seen: Cells,
}

impl World {
    /// The first `uavs` UAVs of the mission, hovering at their starts; `seed` draws the wind
    /// and the sensor noise of `[disturbance]`.
    pub fn new(mission: Mission, uavs: usize, seed: u64) -> Result<World, WorldError> {
        if uavs == 0 {
            return Err(WorldError::NoUavs);
        }
        if uavs > mission.uavs.len() {
            return Err(WorldError::TooManyUavs { asked: uavs, defined: mission.uavs.len() });
        }
        let c = &mission.config;
        let vehicles: Vec<Vehicle> = mission.uavs[..uavs]
            .iter()
            .map(|u| {
                Vehicle::with_belief(
                    c.vehicle,
                    believed(&c.vehicle, &c.disturbance),
                    c.controller,
                    QuadState::at_rest(u.start),
                )
            })
            .collect();
        let dt = c.physics.step;
        let seen = seen_cells(&vehicles, c.params.r_view);
        Ok(World {
            seen,
            vehicles,
            plans: vec![None; uavs],
            dmpc: vec![None; uavs],
            held: vec![None; uavs],
            weather: Weather::new(&c.disturbance, seed, uavs),
            seed,
            step: 0,
            dt,
            mission,
        })
    }

    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// Simulated time, s (an integer number of physics steps, so it never drifts).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    pub fn steps(&self) -> u64 {
        self.step
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn vehicle(&self, i: usize) -> &Vehicle {
        &self.vehicles[i]
    }

    pub fn plan(&self, i: usize) -> Option<&Plan> {
        self.plans[i].as_ref()
    }

    /// The DMPC track vehicle `i` follows, if any.
    pub fn dmpc(&self, i: usize) -> Option<&DmpcTrack> {
        self.dmpc[i].as_ref()
    }

    /// From now on vehicle `i` follows `plan`.
    pub fn set_plan(&mut self, i: usize, plan: Plan) {
        self.plans[i] = Some(plan);
    }

    /// From now on vehicle `i` follows the DMPC track.
    pub fn set_dmpc(&mut self, i: usize, track: DmpcTrack) {
        self.dmpc[i] = Some(track);
    }

    /// From now on vehicle `i` holds `reference`, whatever its plan says.
    pub fn hold(&mut self, i: usize, reference: Reference) {
        self.held[i] = Some(Held { reference, at: self.time() });
    }

    /// From now on vehicle `i` follows `reference` as given at simulated time `at`, carried on
    /// with its velocity and acceleration (an autopilot's setpoint between two of them).
    pub fn follow(&mut self, i: usize, reference: Reference, at: f64) {
        self.held[i] = Some(Held { reference, at });
    }

    /// Vehicle `i` no longer holds: it follows what it is given next (a rejoined agent's plan).
    pub fn release(&mut self, i: usize) {
        self.held[i] = None;
    }

    /// What vehicle `i` is asked to follow now: its plan, or hovering at its start until the first.
    pub fn reference(&self, i: usize, t: f64) -> Reference {
        Guide::of(&self.held, &self.dmpc, &self.plans, &self.mission, i).at(t)
    }

    /// `k` physics steps of every vehicle; what each flew, step by step ([`Flown`]).
    ///
    /// Within the steps nothing the vehicles follow changes (plans change between sensing
    /// instants), and each vehicle's next state depends only on its own state, reference and
    /// gust: so each vehicle flies its `k` steps alone, across the rayon pool's threads, with the
    /// same arithmetic as one step of all at a time.
    pub fn fly(&mut self, k: u64) -> Flown {
        let (dt, n, step0) = (self.dt, self.vehicles.len(), self.step);
        let guides: Vec<Guide<'_>> =
            (0..n).map(|i| Guide::of(&self.held, &self.dmpc, &self.plans, &self.mission, i)).collect();
        let (gust, gusts) = self.weather.split(dt);
        let fly = |(i, (v, g)): (usize, (&mut Vehicle, &mut DVec3))| -> Vec<Kin> {
            (0..k)
                .map(|s| {
                    let step = step0 + s;
                    let r = guides[i].at(step as f64 * dt);
                    v.step_in_wind(&r, dt, gust.mean + *g);
                    gust.advance(i, step, g);
                    let st = v.state();
                    Kin { p: st.p, v: st.v }
                })
                .collect()
        };
        // A few vehicles are not worth a thread's wake-up.
        let per_vehicle: Vec<Vec<Kin>> = if n >= PARALLEL_VEHICLES {
            self.vehicles.par_iter_mut().zip(gusts.par_iter_mut()).enumerate().map(fly).collect()
        } else {
            self.vehicles.iter_mut().zip(gusts.iter_mut()).enumerate().map(fly).collect()
        };
        self.step += k;
        self.seen = seen_cells(&self.vehicles, self.mission.config.params.r_view);
        let mut kin = Vec::with_capacity(n * k as usize);
        for s in 0..k as usize {
            kin.extend(per_vehicle.iter().map(|v| v[s]));
        }
        Flown { first: step0 + 1, n, kin }
    }

    /// What UAV `i` senses at the current time: its own state, the buildings and the bodies
    /// around it, each with the `[disturbance]` section's noise.
    pub fn sense(&self, i: usize) -> Sensed {
        let t = self.time();
        let s = self.vehicles[i].state();
        let target = self.mission.task_at(i, t).map(|task| {
            let ts = self.mission.target_state(i, task, t).unwrap_or_default();
            TargetSeen { task, t, p: ts.p, v: ts.v }
        });
        let d = &self.mission.config.disturbance;
        let view = View::flying(s.p, s.v);
        let mut points = self.scan(i, view);
        for (k, q) in points.iter_mut().enumerate() {
            *q += self.noise(i, Channel::Obstacle, k, d.obstacle_noise_std);
        }
        let mut bodies = self.bodies(i, view, t);
        for (k, b) in bodies.iter_mut().enumerate() {
            b.p += self.noise(i, Channel::BodyPosition, k, d.position_noise_std);
            b.v += self.noise(i, Channel::BodyVelocity, k, d.velocity_noise_std);
        }
        Sensed {
            t,
            p: s.p + self.noise(i, Channel::Position, 0, d.position_noise_std),
            v: s.v + self.noise(i, Channel::Velocity, 0, d.velocity_noise_std),
            target,
            points,
            bodies,
        }
    }

    /// A seeded Gaussian error of `std` per axis for UAV `i` now (none drawn when `std` is 0).
    fn noise(&self, i: usize, channel: Channel, index: usize, std: f64) -> DVec3 {
        if std <= 0.0 {
            return DVec3::ZERO;
        }
        Draw { seed: self.seed, uav: i, step: self.step, channel, index }.normal3() * std
    }

    /// The wind at vehicle `i` now, NED, m/s.
    pub fn wind(&self, i: usize) -> DVec3 {
        self.weather.wind(i)
    }

    /// The bodies UAV `i`'s sensor sees from `view` at `t`: every other vehicle and every
    /// intruder whose surface is within R_view, in the field of view, that no building hides
    /// and that the sensor does not miss, with its true position and velocity ([`World::sense`]
    /// adds the noise).
    pub fn bodies(&self, i: usize, view: View, t: f64) -> Vec<BodySeen> {
        let p = view.p;
        let range = self.mission.config.params.r_view;
        let mut near = Vec::new();
        self.seen.within(p, range, &mut near);
        let vehicles = near.into_iter().filter(|&j| j != i).map(|j| {
            let s = self.vehicles[j].state();
            BodySeen { p: s.p, v: s.v, radius: 0.0 }
        });
        let intruders = self.mission.intruders.iter().map(|x| {
            let s = x.state(t);
            BodySeen { p: s.p, v: s.v, radius: x.radius }
        });
        // Behind a building a body is not seen (judged by its centre).
        let walls = self.buildings_near(p, range);
        vehicles
            .chain(intruders)
            .filter(|b| b.p.distance(p) - b.radius <= range)
            .filter(|b| !walls.iter().any(|(w, _)| w.segment_hits(p, b.p)))
            .filter(|b| self.in_view(view, b.p))
            .enumerate()
            .filter(|(k, _)| !self.missed(i, Channel::MissBody, *k))
            .map(|(_, b)| b)
            .collect()
    }

    /// Whether `q` lies in the sensor's horizontal field of view from `view`.
    fn in_view(&self, view: View, q: DVec3) -> bool {
        let fov = self.mission.config.sensor.fov_deg.to_radians();
        let d = q - view.p;
        if fov >= std::f64::consts::TAU - 1e-9 || d.truncate().length() < 1e-9 {
            return true;
        }
        let off = (d.y.atan2(d.x) - view.bearing).rem_euclid(std::f64::consts::TAU);
        off.min(std::f64::consts::TAU - off) <= 0.5 * fov
    }

    /// Whether UAV `i`'s sensor misses return `index` of `channel` now (`sensor.miss`).
    fn missed(&self, i: usize, channel: Channel, index: usize) -> bool {
        let miss = self.mission.config.sensor.miss;
        miss > 0.0 && Draw { seed: self.seed, uav: i, step: self.step, channel, index }.uniform() < miss
    }

    /// UAV `i`'s distance sensor from `view`, which cannot see through walls: a horizontal
    /// ring of `sensor.rays` rays at the vehicle's height, each returning the first surface it
    /// meets within R_view, and the nearest point of each building within R_view that no other
    /// building hides; only in the field of view, and each return missed with `sensor.miss`.
    pub fn scan(&self, i: usize, view: View) -> Vec<DVec3> {
        let p = view.p;
        let range = self.mission.config.params.r_view;
        let near = self.buildings_near(p, range);
        let mut points = Vec::new();
        for (k, (_, nearest)) in near.iter().enumerate() {
            let hidden = near.iter().enumerate().any(|(j, (c, _))| j != k && c.segment_hits(p, *nearest));
            if !hidden && self.in_view(view, *nearest) && !self.missed(i, Channel::MissNearest, k) {
                points.push(*nearest);
            }
        }
        let rays = self.mission.config.sensor.rays as usize;
        for k in 0..rays {
            let a = k as f64 / rays as f64 * std::f64::consts::TAU;
            let dir = DVec3::new(a.cos(), a.sin(), 0.0);
            if !self.in_view(view, p + dir) || self.missed(i, Channel::MissRay, k) {
                continue;
            }
            let first = near.iter().filter_map(|(b, _)| b.ray_distance(p, dir, range)).min_by(f64::total_cmp);
            if let Some(d) = first {
                points.push(p + dir * d);
            }
        }
        points
    }

    /// The buildings within `range` of `p`, each with its nearest point, in the mission's order.
    fn buildings_near(&self, p: DVec3, range: f64) -> Vec<(&scenario::Building, DVec3)> {
        self.mission
            .buildings
            .iter()
            .filter_map(|b| {
                let n = b.nearest(p);
                (n.distance <= range).then_some((b, n.point))
            })
            .collect()
    }

    /// The arrival times of UAV `i`'s tasks (the instants its 4D goals must be met).
    pub fn arrival_times(&self, i: usize) -> Vec<(usize, f64)> {
        self.mission.uavs[i].tasks.iter().enumerate().map(|(k, t)| (k, t.arrival_time())).collect()
    }

    /// Whether UAV `i` keeps a formation slot at `t` (arrived and not yet done).
    pub fn in_formation(&self, i: usize, t: f64) -> Option<usize> {
        self.mission.uavs[i]
            .tasks
            .iter()
            .position(|task| matches!(*task, Task::Formation { arrive, until } if t >= arrive && t <= until))
    }
}

/// The vehicles' positions in cells of the sensor's range.
fn seen_cells(vehicles: &[Vehicle], r_view: f64) -> Cells {
    Cells::new(vehicles.iter().map(|v| Some(v.state().p)), r_view)
}
