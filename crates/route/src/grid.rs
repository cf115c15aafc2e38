//! A uniform grid of square cells over the ground, each listing the prisms whose grown footprint overlaps it: a segment is tested only against the prisms of the cells it crosses.

use std::collections::HashMap;

use glam::DVec2;

use crate::geometry::Inflated;

/// Cells of `size` m, keyed by their integer coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    size: f64,
    cells: Cells,
}

/// A dense grid over the listed cells' extent needs no hashing, the most of a segment test's
/// time in a city; a map holds grids too sparse for that (two buildings kilometres apart).
#[derive(Debug, Clone, PartialEq)]
enum Cells {
    /// Row-major over `dims` cells from `origin`: cell c's prisms are `items[starts[c]..starts[c + 1]]`.
    Dense {
        origin: (i64, i64),
        dims: (i64, i64),
        starts: Vec<u32>,
        items: Vec<u32>,
    },
    Sparse(HashMap<(i64, i64), Vec<u32>>),
}

/// A dense grid holds at most this many cells.
const DENSE_MAX: i64 = 1 << 20;

impl Grid {
    /// About four cells to a typical footprint (the median grown one's larger side).
    pub fn new(prisms: &[Inflated]) -> Grid {
        let mut sides: Vec<f64> =
            prisms.iter().map(|x| (x.block.hi() - x.block.lo()).max_element()).filter(|s| s.is_finite()).collect();
        sides.sort_by(f64::total_cmp);
        let size = sides.get(sides.len() / 2).copied().unwrap_or(20.0).clamp(2.0, 1e4);
        let mut cells: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
        for (k, x) in prisms.iter().enumerate() {
            let (lo, hi) = (Grid::cell_of(x.block.lo(), size), Grid::cell_of(x.block.hi(), size));
            // A footprint larger than a few thousand cells (a 10 km wall) is listed in every cell
            // it spans; beyond that a prism stands in no grid and is always tested.
            let span = |a: i64, b: i64| b.saturating_sub(a).saturating_add(1);
            if span(lo.0, hi.0).saturating_mul(span(lo.1, hi.1)) > 1_000_000 {
                continue;
            }
            for i in lo.0..=hi.0 {
                for j in lo.1..=hi.1 {
                    cells.entry((i, j)).or_default().push(k as u32);
                }
            }
        }
        Grid { size, cells: Cells::dense(&cells).unwrap_or(Cells::Sparse(cells)) }
    }

    /// The prisms listed in cell `c`.
    fn at(&self, c: (i64, i64)) -> &[u32] {
        match &self.cells {
            Cells::Dense { origin, dims, starts, items } => {
                let (i, j) = (c.0.wrapping_sub(origin.0), c.1.wrapping_sub(origin.1));
                if !(0..dims.0).contains(&i) || !(0..dims.1).contains(&j) {
                    return &[];
                }
                let at = (i * dims.1 + j) as usize;
                &items[starts[at] as usize..starts[at + 1] as usize]
            }
            Cells::Sparse(map) => map.get(&c).map_or(&[], |v| v.as_slice()),
        }
    }

    fn cell_of(p: DVec2, size: f64) -> (i64, i64) {
        ((p.x / size).floor() as i64, (p.y / size).floor() as i64)
    }

    /// Calls `f` with each prism listed in a cell the segment from `a` to `b` crosses (a prism
    /// may come more than once), stopping at the first `false`; returns whether none did. Cells
    /// are walked along the segment (Amanatides and Woo), with the neighbours across any cell
    /// corner it passes within a hair of.
    pub fn all(&self, a: DVec2, b: DVec2, mut f: impl FnMut(usize) -> bool) -> bool {
        let size = self.size;
        let mut visit = |c: (i64, i64)| -> bool { self.at(c).iter().all(|&k| f(k as usize)) };
        let (mut c, end) = (Grid::cell_of(a, size), Grid::cell_of(b, size));
        let d = b - a;
        let step = (if d.x > 0.0 { 1 } else { -1 }, if d.y > 0.0 { 1 } else { -1 });
        let next = |c: i64, s: i64| (c + i64::from(s > 0)) as f64 * size;
        let mut t_max = (
            if d.x != 0.0 { (next(c.0, step.0) - a.x) / d.x } else { f64::INFINITY },
            if d.y != 0.0 { (next(c.1, step.1) - a.y) / d.y } else { f64::INFINITY },
        );
        let t_delta = (
            if d.x != 0.0 { size / d.x.abs() } else { f64::INFINITY },
            if d.y != 0.0 { size / d.y.abs() } else { f64::INFINITY },
        );
        // Far beyond any listed cell (the route layer searches within its bound): nothing there.
        let cells =
            end.0.saturating_sub(c.0).saturating_abs().saturating_add(end.1.saturating_sub(c.1).saturating_abs());
        if cells > 4_000_000 {
            return true;
        }
        for _ in 0..=cells {
            if !visit(c) {
                return false;
            }
            if c == end {
                return true;
            }
            // Through a corner, within a hair: both neighbours too.
            if (t_max.0 - t_max.1).abs() < 1e-9 && !(visit((c.0 + step.0, c.1)) && visit((c.0, c.1 + step.1))) {
                return false;
            }
            if t_max.0 < t_max.1 {
                c.0 += step.0;
                t_max.0 += t_delta.0;
            } else {
                c.1 += step.1;
                t_max.1 += t_delta.1;
            }
        }
        true
    }

    /// The prisms listed in no cell (footprints too large for the grid).
    pub fn unlisted(&self, prisms: usize) -> Vec<usize> {
        let mut listed = vec![false; prisms];
        let mut mark = |list: &[u32]| list.iter().for_each(|&k| listed[k as usize] = true);
        match &self.cells {
            Cells::Dense { items, .. } => mark(items),
            Cells::Sparse(map) => map.values().for_each(|list| mark(list)),
        }
        (0..prisms).filter(|&k| !listed[k]).collect()
    }
}

impl Cells {
    /// The dense form of `cells`, if its extent is small enough.
    fn dense(cells: &HashMap<(i64, i64), Vec<u32>>) -> Option<Cells> {
        let lo = (cells.keys().map(|c| c.0).min()?, cells.keys().map(|c| c.1).min()?);
        let hi = (cells.keys().map(|c| c.0).max()?, cells.keys().map(|c| c.1).max()?);
        let dims = (hi.0.checked_sub(lo.0)?.checked_add(1)?, hi.1.checked_sub(lo.1)?.checked_add(1)?);
        if dims.0.checked_mul(dims.1).is_none_or(|n| n > DENSE_MAX) {
            return None;
        }
        let (mut starts, mut items) = (Vec::with_capacity((dims.0 * dims.1 + 1) as usize), Vec::new());
        for i in 0..dims.0 {
            for j in 0..dims.1 {
                starts.push(u32::try_from(items.len()).ok()?);
                if let Some(list) = cells.get(&(lo.0 + i, lo.1 + j)) {
                    items.extend_from_slice(list);
                }
            }
        }
        starts.push(u32::try_from(items.len()).ok()?);
        Some(Cells::Dense { origin: lo, dims, starts, items })
    }
}
