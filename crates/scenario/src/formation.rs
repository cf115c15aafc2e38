//! Formations (slot offsets per UAV) and the schedule that changes them smoothly over time.

use std::collections::BTreeMap;

use glam::DVec3;

use crate::config::MissionConfig;
use crate::error::{FieldPath, Invalid, invalid};

/// A formation's slots by UAV id.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    pub name: String,
    pub slots: BTreeMap<u32, DVec3>,
}

/// A change of formation blended from `start` to `end` (smoothstep, so slot velocities stay continuous).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub to: usize,
    pub start: f64,
    pub end: f64,
}

/// Every formation and when each is flown.
#[derive(Debug, Clone, PartialEq)]
pub struct Formations {
    pub formations: Vec<Formation>,
    pub initial: usize,
    pub changes: Vec<Change>,
}

impl Formations {
    /// Whether UAV `id` has a slot in every formation the schedule uses.
    pub fn has_slot_everywhere(&self, id: u32) -> Option<&str> {
        std::iter::once(self.initial)
            .chain(self.changes.iter().map(|c| c.to))
            .map(|i| &self.formations[i])
            .find(|f| !f.slots.contains_key(&id))
            .map(|f| f.name.as_str())
    }

    /// UAV `id`'s slot offset (forward, right, down) at `t` and its rate of change.
    pub fn offset(&self, id: u32, t: f64) -> Option<(DVec3, DVec3)> {
        let mut current = self.initial;
        for c in &self.changes {
            if t < c.start {
                break;
            }
            let from = *self.formations[current].slots.get(&id)?;
            let to = *self.formations[c.to].slots.get(&id)?;
            if t < c.end {
                let span = c.end - c.start;
                let s = (t - c.start) / span;
                let blend = s * s * (3.0 - 2.0 * s);
                let rate = 6.0 * s * (1.0 - s) / span;
                return Some((from + (to - from) * blend, (to - from) * rate));
            }
            current = c.to;
        }
        Some((*self.formations[current].slots.get(&id)?, DVec3::ZERO))
    }

    /// The formation flown at `t` (during a change: the one being changed to).
    pub fn name_at(&self, t: f64) -> &str {
        let mut current = self.initial;
        for c in &self.changes {
            if t >= c.start {
                current = c.to;
            }
        }
        &self.formations[current].name
    }
}

/// Checks and compiles the `formation` and `formation_schedule` sections.
pub(crate) fn compile(config: &MissionConfig, has_leader: bool) -> Result<Option<Formations>, Invalid> {
    let root = FieldPath::root();
    if config.formations.is_empty() {
        if config.formation_schedule.is_some() {
            return Err(invalid(root.key("formation_schedule"), "there is no [[formation]] to schedule"));
        }
        return Ok(None);
    }
    let ids: Vec<u32> = config.uavs.iter().map(|u| u.id).collect();
    let mut formations: Vec<Formation> = Vec::new();
    let min_gap = 2.0 * config.params.r_safe;
    for (i, f) in config.formations.iter().enumerate() {
        let base = root.key("formation").index(i);
        if formations.iter().any(|g| g.name == f.name) {
            return Err(invalid(
                base.key("name"),
                format!("\"{}\": a formation with this name is already defined", f.name),
            ));
        }
        let mut slots = BTreeMap::new();
        for (key, offset) in &f.slots {
            let at = base.key("slots").key(key);
            let id: u32 = key
                .parse()
                .map_err(|_| invalid(at.clone(), format!("\"{key}\": slot keys are UAV ids (positive integers)")))?;
            if !ids.contains(&id) {
                return Err(invalid(
                    at,
                    format!("slot for UAV {id}, which the config does not define (UAVs: {ids:?})"),
                ));
            }
            if offset.iter().any(|x| !x.is_finite()) {
                return Err(invalid(at, format!("{offset:?}: offsets must be finite")));
            }
            slots.insert(id, DVec3::from_array(*offset));
        }
        let list: Vec<(&u32, &DVec3)> = slots.iter().collect();
        for (a, (ia, pa)) in list.iter().enumerate() {
            for (ib, pb) in &list[a + 1..] {
                let d = pa.distance(**pb);
                if d < min_gap {
                    return Err(invalid(
                        base.key("slots").key(&ib.to_string()),
                        format!("the slots of UAVs {ia} and {ib} are {d} m apart, closer than 2 r_safe = {min_gap} m"),
                    ));
                }
            }
        }
        formations.push(Formation { name: f.name.clone(), slots });
    }
    let find = |name: &str, at: FieldPath| {
        formations.iter().position(|f| f.name == name).ok_or_else(|| {
            let known: Vec<&str> = formations.iter().map(|f| f.name.as_str()).collect();
            invalid(at, format!("\"{name}\": no formation has this name (known: {known:?})"))
        })
    };
    let (initial, changes) = match &config.formation_schedule {
        None if formations.len() == 1 => (0, Vec::new()),
        None => {
            return Err(invalid(
                root.key("formation"),
                "several formations need a [formation_schedule] saying when each is flown",
            ));
        }
        Some(s) => {
            let base = root.key("formation_schedule");
            let initial = find(&s.initial, base.key("initial"))?;
            let mut changes: Vec<Change> = Vec::new();
            for (i, c) in s.changes.iter().enumerate() {
                let at = base.key("change").index(i);
                let to = find(&c.to, at.key("to"))?;
                if !(c.start.is_finite() && c.end.is_finite() && c.end > c.start) {
                    return Err(invalid(at.key("end"), format!("{}: must be after start = {}", c.end, c.start)));
                }
                if let Some(prev) = changes.last()
                    && c.start < prev.end
                {
                    return Err(invalid(
                        at.key("start"),
                        format!("{}: starts before the previous change ends at {}", c.start, prev.end),
                    ));
                }
                changes.push(Change { to, start: c.start, end: c.end });
            }
            (initial, changes)
        }
    };
    if !has_leader {
        return Err(invalid(root.key("formation"), "formations fly around a virtual leader: add a [leader] path"));
    }
    Ok(Some(Formations { formations, initial, changes }))
}
