//! Ground truth as the run goes: separations, collisions, arrival errors, formation errors, the 10 Hz track.

use std::collections::BTreeMap;

use glam::DVec3;
use results::{BuildingAt, IntruderAt, PairAt, Sample, TrackPoint, UavAt};
use scenario::{Mission, TaskKind};

use rayon::prelude::*;

use crate::near::Cells;
use crate::world::{Flown, Kin, PARALLEL_VEHICLES, World};

/// The error of one UAV at one of its arrival times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    pub uav: u32,
    pub task: usize,
    pub kind: TaskKind,
    pub time: f64,
    pub position_error: f64,
    pub velocity_error: f64,
}

/// Accumulates ground truth while the world runs.
#[derive(Debug, Clone)]
pub struct Recorder {
    r_collision: f64,
    r_safe: f64,
    /// The smallest separation so far (infinite until two UAVs were compared), and where.
    pub min_separation: f64,
    pub min_separation_at: Option<PairAt>,
    /// The closest approach to a building so far (infinite without buildings), and where.
    pub min_obstacle_distance: f64,
    pub min_obstacle_at: Option<BuildingAt>,
    /// The lowest altitude flown so far, and where.
    pub min_altitude: f64,
    pub min_altitude_at: Option<UavAt>,
    pub uav_uav_collisions: u32,
    pub uav_obstacle_collisions: u32,
    pub uav_ground_collisions: u32,
    ground_in_collision: Vec<bool>,
    /// The closest approach to an intruder's surface so far (infinite without intruders), and where.
    pub min_intruder_distance: f64,
    pub min_intruder_at: Option<IntruderAt>,
    pub uav_intruder_collisions: u32,
    /// Per UAV, per intruder.
    intruder_in_collision: Vec<bool>,
    /// The pairs (i < j) closer than r_collision at the last step, sorted.
    pairs_in_collision: Vec<(usize, usize)>,
    /// Scratch for the candidates a cell query finds.
    near: Vec<usize>,
    obstacle_in_collision: Vec<bool>,
    pub arrivals: Vec<Arrival>,
    pending: Vec<Vec<(usize, f64)>>,
    pub formation_error_sum: f64,
    pub formation_normalized_sum: f64,
    pub formation_samples: u64,
    pub samples: Vec<Sample>,
    /// Flown cost terms per UAV: path length, neighbour and obstacle conflict integrals, speed excess.
    pub flown_length: Vec<f64>,
    pub conflict_integral: Vec<f64>,
    pub obstacle_integral: Vec<f64>,
    pub speed_excess: Vec<f64>,
    /// The fastest each UAV flew (10 Hz samples), m/s.
    pub max_speed: Vec<f64>,
    /// The farthest each vehicle was from the reference it was told to fly, at the 10 Hz samples.
    pub max_deviation: Vec<f64>,
    /// The same terms while tracking, per (task, leg of the path it follows), with the slot's own path length.
    pub tracking: Vec<BTreeMap<(usize, usize), TrackingTerms>>,
    last_p: Vec<DVec3>,
    last_target: Vec<Option<DVec3>>,
}

/// Two UAVs nearer than the reach at one step (i < j).
#[derive(Debug, Clone, Copy)]
struct Close {
    i: usize,
    j: usize,
    d: f64,
}

/// What one step's positions give, measured apart from the recorder's state.
#[derive(Debug, Clone, Default)]
struct Measured {
    /// Every pair nearer than the reach, by (i, j).
    pairs: Vec<Close>,
    /// At 100 Hz (parry queries cost more than the pair distances): each UAV's nearest building
    /// and its distance.
    buildings: Option<Vec<Option<(usize, f64)>>>,
}

impl Measured {
    fn of(m: &Mission, step: u64, kin: &[Kin], reach: f64) -> Measured {
        let cells = Cells::new(kin.iter().map(|k| Some(k.p)), reach);
        let mut near = Vec::new();
        let mut pairs = Vec::new();
        for (i, ki) in kin.iter().enumerate() {
            cells.within(ki.p, reach, &mut near);
            for &j in near.iter().filter(|&&j| j > i) {
                let d = ki.p.distance(kin[j].p);
                if d < reach {
                    pairs.push(Close { i, j, d });
                }
            }
        }
        Measured { pairs, buildings: Measured::buildings(m, step, kin) }
    }

    /// As [`Measured::of`], looking only at the `candidates` (sorted, i < j): every pair that
    /// can be nearer than `reach` at this step.
    fn among(m: &Mission, step: u64, kin: &[Kin], reach: f64, candidates: &[Pair]) -> Measured {
        let pairs = candidates
            .iter()
            .filter_map(|&Pair { i, j }| {
                let d = kin[i].p.distance(kin[j].p);
                (d < reach).then_some(Close { i, j, d })
            })
            .collect();
        Measured { pairs, buildings: Measured::buildings(m, step, kin) }
    }

    fn buildings(m: &Mission, step: u64, kin: &[Kin]) -> Option<Vec<Option<(usize, f64)>>> {
        step.is_multiple_of(10)
            .then(|| kin.iter().map(|k| m.nearest_building(k.p).map(|(b, nr)| (b, nr.distance))).collect())
    }
}

/// Two UAVs (i < j).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Pair {
    i: usize,
    j: usize,
}

/// Every pair (sorted) that can be nearer than `reach` at one of `steps`, or None when the
/// steps give no finite bound (a position or the reach not finite). Each UAV stays within its
/// largest displacement `s_i` from where it was at the first step, so a pair `d0` apart there
/// is at least `d0 - s_i - s_j` apart at every step: the pairs for which that is below `reach`
/// are the only ones to measure.
fn candidates(steps: &[(u64, &[Kin])], reach: f64, parallel: bool) -> Option<Vec<Pair>> {
    let (_, start) = steps.first()?;
    let n = start.len();
    // NaN (a position not finite) wins over any number, so that it is seen below.
    let widest = |a: f64, b: f64| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) };
    let shift = |i: usize| steps.iter().map(|(_, kin)| kin[i].p.distance(start[i].p)).fold(0.0, widest);
    let shifts: Vec<f64> =
        if parallel { (0..n).into_par_iter().map(shift).collect() } else { (0..n).map(shift).collect() };
    let largest = shifts.iter().copied().fold(0.0, widest);
    let size = reach + 2.0 * largest;
    if !(size.is_finite() && size > 0.0) {
        return None;
    }
    let cells = Cells::new(start.iter().map(|k| Some(k.p)), size);
    let near = |i: usize| -> Vec<Pair> {
        let p = start[i].p;
        let mut near = Vec::new();
        cells.within(p, reach + shifts[i] + largest, &mut near);
        near.into_iter()
            .filter(|&j| j > i && p.distance(start[j].p) - shifts[i] - shifts[j] < reach)
            .map(|j| Pair { i, j })
            .collect()
    };
    let per_uav: Vec<Vec<Pair>> =
        if parallel { (0..n).into_par_iter().map(near).collect() } else { (0..n).map(near).collect() };
    Some(per_uav.concat())
}

/// Eq. 19's terms accumulated while a UAV keeps its formation slot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingTerms {
    pub time: f64,
    pub flown_length: f64,
    pub target_length: f64,
    pub conflict_integral: f64,
    pub obstacle_integral: f64,
    pub speed_excess: f64,
}

impl Recorder {
    pub fn new(world: &World) -> Self {
        let n = world.len();
        let p = &world.mission().config.params;
        let pending = (0..n)
            .map(|i| {
                let mut a = world.arrival_times(i);
                a.reverse();
                a
            })
            .collect();
        Recorder {
            r_collision: p.r_collision,
            r_safe: p.r_safe,
            min_separation: f64::INFINITY,
            min_separation_at: None,
            min_obstacle_distance: f64::INFINITY,
            min_obstacle_at: None,
            min_altitude: f64::INFINITY,
            min_altitude_at: None,
            uav_uav_collisions: 0,
            uav_obstacle_collisions: 0,
            uav_ground_collisions: 0,
            ground_in_collision: vec![false; n],
            min_intruder_distance: f64::INFINITY,
            min_intruder_at: None,
            uav_intruder_collisions: 0,
            intruder_in_collision: vec![false; n * world.mission().intruders.len()],
            pairs_in_collision: Vec::new(),
            near: Vec::new(),
            obstacle_in_collision: vec![false; n],
            arrivals: Vec::new(),
            pending,
            formation_error_sum: 0.0,
            formation_normalized_sum: 0.0,
            formation_samples: 0,
            samples: Vec::new(),
            flown_length: vec![0.0; n],
            conflict_integral: vec![0.0; n],
            obstacle_integral: vec![0.0; n],
            speed_excess: vec![0.0; n],
            max_speed: vec![0.0; n],
            max_deviation: vec![0.0; n],
            tracking: vec![BTreeMap::new(); n],
            last_target: vec![None; n],
            last_p: (0..n).map(|i| world.vehicle(i).state().p).collect(),
        }
    }

    /// After each step of a flown period ([`Flown`]), in order: separations (a collision counts
    /// once per encounter), buildings and arrivals. The pairs and building distances are measured for every step at
    /// once across the threads: the smallest separation only shrinks, so a pair no nearer than
    /// it (or than r_collision) at the period's start changes nothing at any of its steps.
    pub fn after_steps(&mut self, m: &Mission, flown: &Flown, dt: f64) {
        let steps: Vec<(u64, &[Kin])> = flown.steps().collect();
        let Some((&(step, kin), rest)) = steps.split_first() else { return };
        // The first step alone: before any separation is known every pair is within reach.
        let first = Measured::of(m, step, kin, self.min_separation.max(self.r_collision));
        self.take(m, step as f64 * dt, kin, first);
        let reach = self.min_separation.max(self.r_collision);
        let parallel = flown.n >= PARALLEL_VEHICLES;
        let pairs = candidates(rest, reach, parallel);
        let measure = |&(step, kin): &(u64, &[Kin])| match &pairs {
            Some(pairs) => Measured::among(m, step, kin, reach, pairs),
            None => Measured::of(m, step, kin, reach),
        };
        let measured: Vec<Measured> =
            if parallel { rest.par_iter().map(measure).collect() } else { rest.iter().map(measure).collect() };
        for (&(step, kin), measured) in rest.iter().zip(measured) {
            self.take(m, step as f64 * dt, kin, measured);
        }
    }

    /// One step's records, from what was measured of it.
    fn take(&mut self, m: &Mission, t: f64, kin: &[Kin], measured: Measured) {
        let n = kin.len();
        let ids: Vec<u32> = m.uavs[..n].iter().map(|u| u.id).collect();
        let mut colliding = Vec::new();
        for i in 0..n {
            let pi = kin[i].p;
            // The ground: z = 0, NED.
            let altitude = -pi.z;
            if altitude < self.min_altitude {
                self.min_altitude = altitude;
                self.min_altitude_at = Some(UavAt { t_s: t, uav: ids[i] });
            }
            let grounded = altitude < self.r_collision;
            if grounded && !self.ground_in_collision[i] {
                self.uav_ground_collisions += 1;
            }
            self.ground_in_collision[i] = grounded;
            let intruders = &m.intruders;
            for (k, x) in intruders.iter().enumerate() {
                let d = x.state(t).p.distance(pi) - x.radius;
                if d < self.min_intruder_distance {
                    self.min_intruder_distance = d;
                    self.min_intruder_at = Some(IntruderAt { t_s: t, uav: ids[i], intruder: x.id.clone() });
                }
                let hit = d < self.r_collision;
                let slot = i * intruders.len() + k;
                if hit && !self.intruder_in_collision[slot] {
                    self.uav_intruder_collisions += 1;
                }
                self.intruder_in_collision[slot] = hit;
            }
            while let Some(&(task, at)) = self.pending[i].last() {
                if t + 1e-9 < at {
                    break;
                }
                self.pending[i].pop();
                if let Some(target) = m.target_state(i, task, t) {
                    let s = kin[i];
                    self.arrivals.push(Arrival {
                        uav: ids[i],
                        task,
                        kind: m.uavs[i].tasks[task].kind(),
                        time: at,
                        position_error: (s.p - target.p).length(),
                        velocity_error: (s.v - target.v).length(),
                    });
                }
            }
        }
        // In index order, as a pass over every pair would take them.
        for Close { i, j, d } in measured.pairs {
            if d < self.min_separation {
                self.min_separation = d;
                self.min_separation_at = Some(PairAt { t_s: t, uavs: [ids[i], ids[j]] });
            }
            if d < self.r_collision {
                if self.pairs_in_collision.binary_search(&(i, j)).is_err() {
                    self.uav_uav_collisions += 1;
                }
                colliding.push((i, j));
            }
        }
        self.pairs_in_collision = colliding;
        if let Some(buildings) = measured.buildings {
            for (i, nearest) in buildings.into_iter().enumerate() {
                let d = nearest.map_or(f64::INFINITY, |(_, d)| d);
                if let Some((k, _)) = nearest
                    && d < self.min_obstacle_distance
                {
                    self.min_obstacle_distance = d;
                    self.min_obstacle_at =
                        Some(BuildingAt { t_s: t, uav: ids[i], building: m.buildings[k].id().to_string() });
                }
                let hit = d < self.r_collision;
                if hit && !self.obstacle_in_collision[i] {
                    self.uav_obstacle_collisions += 1;
                }
                self.obstacle_in_collision[i] = hit;
            }
        }
    }

    /// At 10 Hz: the track, formation errors and the flown cost integrals.
    pub fn sample(&mut self, world: &World, dt: f64) {
        let n = world.len();
        let t = world.time();
        let m = world.mission();
        let v_max = m.config.params.v_max;
        let mut uavs = Vec::with_capacity(n);
        let cells = Cells::new((0..n).map(|i| Some(world.vehicle(i).state().p)), self.r_safe);
        let mut near = std::mem::take(&mut self.near);
        for i in 0..n {
            let s = world.vehicle(i).state();
            let r = world.reference(i, t);
            uavs.push(TrackPoint {
                p: s.p.to_array(),
                v: s.v.to_array(),
                p_ref: r.p.to_array(),
                v_ref: r.v.to_array(),
            });
            let step = s.p.distance(self.last_p[i]);
            self.flown_length[i] += step;
            self.last_p[i] = s.p;
            self.max_speed[i] = self.max_speed[i].max(s.v.length());
            self.max_deviation[i] = self.max_deviation[i].max(s.p.distance(r.p));
            let over = (s.v.length() - v_max).max(0.0) / v_max;
            let speed = over * over * dt;
            self.speed_excess[i] += speed;
            let mut conflict = 0.0;
            cells.within(s.p, self.r_safe, &mut near);
            for &j in near.iter().filter(|&&j| j != i) {
                let d = s.p.distance(world.vehicle(j).state().p);
                if d < self.r_safe {
                    conflict += (self.r_safe - d).powi(2) * dt;
                }
            }
            self.conflict_integral[i] += conflict;
            let mut obstacle = 0.0;
            if let Some((_, nr)) = m.nearest_building(s.p)
                && nr.distance < self.r_safe
            {
                obstacle = (self.r_safe - nr.distance).powi(2) * dt;
            }
            self.obstacle_integral[i] += obstacle;
            let tracking = world.in_formation(i, t).and_then(|task| m.target_state(i, task, t));
            let leg = world.in_formation(i, t).and_then(|task| Some((task, m.task_path(i, task)?.leg_at(t)?)));
            if let (Some(target), Some(prev), Some(leg)) = (tracking, self.last_target[i], leg) {
                let tr = self.tracking[i].entry(leg).or_default();
                tr.time += dt;
                tr.flown_length += step;
                tr.target_length += target.p.distance(prev);
                tr.conflict_integral += conflict;
                tr.obstacle_integral += obstacle;
                tr.speed_excess += speed;
            }
            self.last_target[i] = tracking.map(|x| x.p);
            if let Some(task) = world.in_formation(i, t)
                && let (Some(target), Some(f)) = (m.target_state(i, task, t), m.formations.as_ref())
            {
                let e = (s.p - target.p).length();
                self.formation_error_sum += e;
                self.formation_normalized_sum += e / formation_spacing(f, f.name_at(t), &m.uavs[..n]);
                self.formation_samples += 1;
            }
        }
        self.near = near;
        self.samples.push(Sample { t, uavs });
    }
}

/// The smallest distance between two slots of the named formation among the flying UAVs.
fn formation_spacing(f: &scenario::Formations, name: &str, uavs: &[scenario::Uav]) -> f64 {
    let Some(form) = f.formations.iter().find(|x| x.name == name) else { return 1.0 };
    let slots: Vec<DVec3> = uavs.iter().filter_map(|u| form.slots.get(&u.id).copied()).collect();
    let mut best = f64::INFINITY;
    for (i, a) in slots.iter().enumerate() {
        for b in &slots[i + 1..] {
            best = best.min(a.distance(*b));
        }
    }
    if best.is_finite() { best } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::near::uniform;

    #[test]
    fn the_candidates_hold_every_pair_nearer_than_the_reach_at_any_step() {
        let (n, k) = (200, 25);
        let mut next = uniform(5, -1.0, 1.0);
        let mut p: Vec<DVec3> = (0..n).map(|_| DVec3::new(next(), next(), next()) * 12.0).collect();
        let v: Vec<DVec3> = (0..n).map(|_| DVec3::new(next(), next(), next()) * 0.05).collect();
        let mut kin = Vec::new();
        for _ in 0..k {
            for i in 0..n {
                p[i] += v[i] + DVec3::new(next(), next(), next()) * 0.01;
                kin.push(Kin { p: p[i], v: v[i] });
            }
        }
        let steps: Vec<(u64, &[Kin])> = (0..).zip(kin.chunks(n)).collect();
        for reach in [0.5, 1.5, 3.0] {
            for parallel in [false, true] {
                let pairs = candidates(&steps, reach, parallel).expect("finite");
                assert!(pairs.windows(2).all(|w| w[0] < w[1]), "sorted, no repeats");
                let mut seen = 0;
                for (_, kin) in &steps {
                    for i in 0..n {
                        for j in i + 1..n {
                            if kin[i].p.distance(kin[j].p) < reach {
                                seen += 1;
                                assert!(pairs.binary_search(&Pair { i, j }).is_ok(), "{i}-{j} at reach {reach}");
                            }
                        }
                    }
                }
                assert!(seen > 0, "some pair comes within {reach}");
                assert!(pairs.len() < n * (n - 1) / 2 / 5, "{} candidates at reach {reach}", pairs.len());
            }
        }
        // A position that is not finite gives no bound: the caller measures every pair.
        let mut lost = kin.clone();
        lost[3 * n + 7].p.x = f64::NAN;
        let steps: Vec<(u64, &[Kin])> = (0..).zip(lost.chunks(n)).collect();
        assert!(candidates(&steps, 2.0, false).is_none());
        assert!(candidates(&steps[..1], f64::INFINITY, false).is_none());
    }
}
