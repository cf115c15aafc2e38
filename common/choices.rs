//! The choices every program's command line shares: which planner and which solver (spelled as
//! clap's `ValueEnum` names them, so the launcher passes them on to its children unchanged).

use clap::ValueEnum;
use planner::SolverKind;
use world::PlannerKind;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlannerArg {
    /// Improved tau-G with decentralized receding horizon optimization (this project's method).
    Taug,
    /// The DMPC baseline (MATH.md 7).
    Dmpc,
}

impl PlannerArg {
    pub fn kind(self) -> PlannerKind {
        match self {
            PlannerArg::Taug => PlannerKind::TauG,
            PlannerArg::Dmpc => PlannerKind::Dmpc,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Sequential quadratic programming (SLSQP).
    Sqp,
    /// Particle swarm optimization.
    Pso,
}

impl SolverArg {
    pub fn kind(self) -> SolverKind {
        match self {
            SolverArg::Sqp => SolverKind::Sqp,
            SolverArg::Pso => SolverKind::Pso,
        }
    }
}
