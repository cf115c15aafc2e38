//! Many seeds of one comparison: each metric's mean, standard deviation, minimum and maximum
//! over the runs, per planner or solver.

use results::Metrics;
use serde::Serialize;

/// A metric reported across seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SeedMetric {
    WorstArrivalPosition,
    WorstArrivalVelocity,
    FormationError,
    MinSeparation,
    MinBuildingDistance,
    Collisions,
    MissedArrivals,
    UnresolvedConflicts,
    CostTotal,
    CostTracking,
    ReplansPerUav,
    SolveP99,
    PlannerCpuPerUavSecond,
}

impl SeedMetric {
    pub const ALL: [SeedMetric; 13] = [
        SeedMetric::WorstArrivalPosition,
        SeedMetric::WorstArrivalVelocity,
        SeedMetric::FormationError,
        SeedMetric::MinSeparation,
        SeedMetric::MinBuildingDistance,
        SeedMetric::Collisions,
        SeedMetric::MissedArrivals,
        SeedMetric::UnresolvedConflicts,
        SeedMetric::CostTotal,
        SeedMetric::CostTracking,
        SeedMetric::ReplansPerUav,
        SeedMetric::SolveP99,
        SeedMetric::PlannerCpuPerUavSecond,
    ];

    pub fn label(self) -> &'static str {
        match self {
            SeedMetric::WorstArrivalPosition => "worst arrival position error (m)",
            SeedMetric::WorstArrivalVelocity => "worst arrival velocity error (m/s)",
            SeedMetric::FormationError => "formation error (m)",
            SeedMetric::MinSeparation => "min separation (m)",
            SeedMetric::MinBuildingDistance => "min building distance (m)",
            SeedMetric::Collisions => "collisions (all kinds)",
            SeedMetric::MissedArrivals => "missed arrivals",
            SeedMetric::UnresolvedConflicts => "unresolved conflicts",
            SeedMetric::CostTotal => "cost, whole run (eq. 19)",
            SeedMetric::CostTracking => "cost, tracking (eq. 19)",
            SeedMetric::ReplansPerUav => "receding optimizations per UAV",
            SeedMetric::SolveP99 => "local problem p99 (ms)",
            SeedMetric::PlannerCpuPerUavSecond => "planner, every tick, per UAV-second (ms)",
        }
    }

    /// The metric's value in one run; None where the run has nothing to measure it on.
    pub fn of(self, m: &Metrics) -> Option<f64> {
        let worst = |f: fn(&results::ArrivalMetric) -> f64| m.arrivals.iter().map(f).reduce(f64::max);
        match self {
            SeedMetric::WorstArrivalPosition => worst(|a| a.max_position_error_m),
            SeedMetric::WorstArrivalVelocity => worst(|a| a.max_velocity_error_mps),
            SeedMetric::FormationError => (m.formation.samples > 0).then_some(m.formation.mean_position_error_m),
            SeedMetric::MinSeparation => m.min_separation_m,
            SeedMetric::MinBuildingDistance => m.min_obstacle_distance_m,
            SeedMetric::Collisions => Some(f64::from(m.collisions.total())),
            SeedMetric::MissedArrivals => Some(m.missed_arrivals.len() as f64),
            SeedMetric::UnresolvedConflicts => Some(m.unresolved_conflicts as f64),
            SeedMetric::CostTotal => Some(m.cost.total),
            SeedMetric::CostTracking => (!m.cost.tracking_legs.is_empty()).then_some(m.cost.tracking),
            SeedMetric::ReplansPerUav => Some(m.replans_per_uav_mean),
            SeedMetric::SolveP99 => Some(m.local_solve_ms.p99),
            SeedMetric::PlannerCpuPerUavSecond => Some(m.planner_cpu.ms_per_sim_s),
        }
    }
}

/// Mean, standard deviation (of the sample, n - 1), minimum and maximum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// Runs that had a value.
    pub runs: usize,
}

impl Spread {
    pub fn of(values: &[f64]) -> Option<Spread> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Spread { mean, std: var.sqrt(), min, max, runs: n })
    }

    /// `mean ± std [min, max]`.
    pub fn show(&self) -> String {
        format!("{} ± {} [{}, {}]", num(self.mean), num(self.std), num(self.min), num(self.max))
    }
}

/// Four significant figures, without exponent for the usual ranges.
fn num(x: f64) -> String {
    // Below what the table shows (the sum of equal values is not always exact).
    if x.abs() < 1e-9 {
        "0".to_string()
    } else if x.fract() == 0.0 && x.abs() < 1e6 {
        // Counts (collisions, misses) read as counts.
        format!("{x:.0}")
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.3}")
    } else {
        format!("{x:.4}")
    }
}

/// One metric across seeds for each side of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpreadRow {
    pub metric: SeedMetric,
    pub sides: Vec<Option<Spread>>,
}

/// The seeds flown and every metric across them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Across {
    pub seeds: Vec<u64>,
    pub rows: Vec<SpreadRow>,
}

/// Every metric across the runs of each side (the runs of one side share a planner or solver).
pub fn spreads(sides: &[Vec<&Metrics>]) -> Vec<SpreadRow> {
    SeedMetric::ALL
        .iter()
        .map(|&metric| SpreadRow {
            metric,
            sides: sides
                .iter()
                .map(|runs| Spread::of(&runs.iter().filter_map(|m| metric.of(m)).collect::<Vec<f64>>()))
                .collect(),
        })
        .collect()
}

/// One run per side: each metric's value, as a markdown table with one column per side name.
pub fn values(names: &[&str], runs: &[&Metrics]) -> String {
    let mut o = format!("| metric | {} |\n|---|{}\n", names.join(" | "), "---|".repeat(names.len()));
    for metric in SeedMetric::ALL {
        let cells: Vec<String> = runs.iter().map(|m| metric.of(m).map_or("–".to_string(), num)).collect();
        o.push_str(&format!("| {} | {} |\n", metric.label(), cells.join(" | ")));
    }
    o
}

/// The markdown table of `rows` with one column per side name.
pub fn table(names: &[&str], rows: &[SpreadRow]) -> String {
    let mut o = format!("| metric | {} |\n|---|{}\n", names.join(" | "), "---|".repeat(names.len()));
    for r in rows {
        let cells: Vec<String> = r.sides.iter().map(|s| s.map_or("–".to_string(), |s| s.show())).collect();
        o.push_str(&format!("| {} | {} |\n", r.metric.label(), cells.join(" | ")));
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_the_sample_statistics() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((s.mean, s.min, s.max, s.runs), (2.5, 1.0, 4.0, 4));
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(&[7.0]).unwrap().std, 0.0);
        assert_eq!(Spread::of(&[]), None);
        assert_eq!(Spread::of(&[0.5, 1.5]).unwrap().show(), "1 ± 0.7071 [0.5000, 1.500]");
    }
}
