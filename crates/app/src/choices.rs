//! The choices every program's command line shares: which planner and which solver, spelled as
//! clap's `ValueEnum` names them, so the launcher passes them on to its children unchanged.

use clap::{Args, ValueEnum};
use planner::{PlannerKind, SolverKind};

/// What every program is told about planning: the planner, the solver and the seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Args)]
pub struct Planning {
    /// Which planner the UAVs run.
    #[arg(long, value_enum, default_value_t = PlannerArg::Taug)]
    pub planner: PlannerArg,
    /// Override the config's solver (of tau-G's local problem).
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
}

impl Planning {
    pub fn planner(&self) -> PlannerKind {
        self.planner.kind()
    }

    pub fn solver(&self) -> Option<SolverKind> {
        self.solver.map(SolverArg::kind)
    }

    /// The same choices as command-line flags, for a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = vec!["--planner".to_string(), arg_name(self.planner)];
        if let Some(s) = self.solver {
            out.extend(["--solver".to_string(), arg_name(s)]);
        }
        if let Some(seed) = self.seed {
            out.extend(["--seed".to_string(), seed.to_string()]);
        }
        out
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlannerArg {
    /// Improved tau-G with decentralized receding horizon optimization (this project's method).
    Taug,
    /// The DMPC baseline (MATH.md 7).
    Dmpc,
    /// The DMPC baseline tracking a timed reference that meets every arrival time and velocity
    /// (MATH.md 10).
    DmpcTimed,
}

impl PlannerArg {
    pub fn kind(self) -> PlannerKind {
        match self {
            PlannerArg::Taug => PlannerKind::TauG,
            PlannerArg::Dmpc => PlannerKind::Dmpc,
            PlannerArg::DmpcTimed => PlannerKind::DmpcTimed,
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

/// A choice as the command line spells it, to pass on to a child process.
pub fn arg_name(v: impl ValueEnum) -> String {
    v.to_possible_value().map_or(String::new(), |p| p.get_name().to_string())
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        planning: Planning,
    }

    #[test]
    fn planning_flags_pass_on_unchanged() {
        let p = Planning { planner: PlannerArg::Dmpc, solver: Some(SolverArg::Pso), seed: Some(7) };
        let args = p.to_args();
        let back = Cli::try_parse_from(std::iter::once("prog".to_string()).chain(args)).unwrap();
        assert_eq!(back.planning, p);
        let default = Cli::try_parse_from(["prog"]).unwrap().planning;
        assert_eq!((default.planner(), default.solver(), default.seed), (PlannerKind::TauG, None, None));
    }

    #[test]
    fn every_choice_reads_back_from_its_own_spelling() {
        for p in PlannerArg::value_variants() {
            assert_eq!(PlannerArg::from_str(&arg_name(*p), false), Ok(*p));
        }
        for s in SolverArg::value_variants() {
            assert_eq!(SolverArg::from_str(&arg_name(*s), false), Ok(*s));
        }
        assert_eq!(arg_name(PlannerArg::Dmpc), "dmpc");
        assert_eq!(PlannerArg::Taug.kind(), PlannerKind::TauG);
        assert_eq!(SolverArg::Pso.kind(), SolverKind::Pso);
    }
}
