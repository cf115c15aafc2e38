//! What the distance sensor has seen: obstacle points remembered on a voxel grid, so a UAV planning
//! on sensing alone still knows the wall it passed a moment ago.

use std::collections::BTreeMap;

use glam::DVec3;

/// Points closer than this share a voxel: one is kept, m.
const VOXEL: f64 = 0.5;

/// Remembered obstacle points, one per voxel, the most recently seen kept when full.
#[derive(Debug, Clone, Default)]
pub struct Memory {
    /// Voxel → (point, when last seen).
    points: BTreeMap<(i64, i64, i64), (DVec3, f64)>,
    capacity: usize,
    /// Counts the voxels gained or forgotten: what is remembered changed when it did.
    revision: u64,
}

impl Memory {
    /// A memory of at most `capacity` points (0: remember nothing beyond the current scan).
    pub fn new(capacity: usize) -> Memory {
        Memory { points: BTreeMap::new(), capacity, revision: 0 }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Takes a scan at `t`; beyond the capacity the points seen longest ago are forgotten.
    pub fn insert(&mut self, points: &[DVec3], t: f64) {
        for p in points {
            let key = ((p.x / VOXEL).floor() as i64, (p.y / VOXEL).floor() as i64, (p.z / VOXEL).floor() as i64);
            if self.points.insert(key, (*p, t)).is_none() {
                self.revision += 1;
            }
        }
        if self.points.len() > self.capacity {
            let mut seen: Vec<((i64, i64, i64), f64)> = self.points.iter().map(|(k, (_, t))| (*k, *t)).collect();
            // Oldest first; ties by voxel, so the same scans always leave the same memory.
            seen.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let excess = self.points.len() - self.capacity;
            for (k, _) in seen.into_iter().take(excess) {
                self.points.remove(&k);
            }
            self.revision += 1;
        }
    }

    /// Changes whenever a voxel is gained or forgotten.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Every remembered point, in voxel order.
    pub fn points(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.points.values().map(|(q, _)| *q)
    }

    /// The remembered points within `radius` of `p`, in voxel order.
    pub fn near(&self, p: DVec3, radius: f64) -> Vec<DVec3> {
        let r2 = radius * radius;
        self.points.values().map(|(q, _)| *q).filter(|q| q.distance_squared(p) <= r2).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_kept_once_per_voxel_and_the_oldest_go_first() {
        let mut m = Memory::new(3);
        m.insert(&[DVec3::new(0.1, 0.1, -20.1), DVec3::new(0.2, 0.2, -20.2)], 0.0);
        assert_eq!(m.len(), 1, "the same voxel");
        m.insert(&[DVec3::new(5.0, 0.0, -20.0), DVec3::new(9.0, 0.0, -20.0)], 1.0);
        m.insert(&[DVec3::new(13.0, 0.0, -20.0)], 2.0);
        assert_eq!(m.len(), 3);
        assert!(m.near(DVec3::new(0.0, 0.0, -20.0), 1.0).is_empty(), "the oldest went");
        assert_eq!(m.near(DVec3::new(10.0, 0.0, -20.0), 4.0).len(), 2);
    }
}
