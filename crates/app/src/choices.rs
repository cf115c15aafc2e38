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
    /// A choice the chosen planner would ignore is refused: the DMPC baselines solve their QP
    /// with Clarabel, so `--solver` (tau-G's local solver) means nothing to them.
    pub fn check(&self) -> Result<(), String> {
        match (self.planner, self.solver) {
            (PlannerArg::Dmpc | PlannerArg::DmpcTimed, Some(s)) => Err(format!(
                "--solver {}: chooses tau-G's local solver; --planner {} solves its QP with Clarabel and would ignore it",
                arg_name(s),
                arg_name(self.planner)
            )),
            _ => Ok(()),
        }
    }

    pub fn planner(&self) -> PlannerKind {
        self.planner.kind()
    }

    pub fn solver(&self) -> Option<SolverKind> {
        self.solver.map(SolverArg::kind)
    }

    /// The digest of the mission a program loaded from `file` and flies with these choices: the
    /// config's every setting, then the planner, the solver and the seed in force (a flag and
    /// the config's value that agree count as the same).
    pub fn digest(&self, file: &std::path::Path, config: &scenario::MissionConfig) -> proto::MissionDigest {
        let mut settings = config.settings();
        let solver = self.solver.map_or_else(|| config.planner.solver.to_string(), arg_name);
        settings.push(("--planner".into(), arg_name(self.planner)));
        settings.push(("--solver".into(), solver));
        settings.push(("--seed".into(), self.seed.unwrap_or(config.mission.seed).to_string()));
        proto::MissionDigest::of(&file.display().to_string(), &settings)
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
    fn a_flag_that_agrees_with_the_config_is_the_same_mission_and_one_that_does_not_is_named() {
        let text = include_str!("../../../configs/crossing.toml").replace("end_time", "seed = 7\nend_time");
        let config = scenario::Mission::from_toml("m.toml", &text).unwrap().config;
        let file = std::path::Path::new("m.toml");
        let plain = Planning { planner: PlannerArg::Taug, solver: None, seed: None };
        let said = Planning { planner: PlannerArg::Taug, solver: Some(SolverArg::Sqp), seed: Some(7) };
        assert_eq!(plain.digest(file, &config).whole, said.digest(file, &config).whole);
        let pso = Planning { solver: Some(SolverArg::Pso), ..plain };
        assert_eq!(
            plain.digest(file, &config).first_difference(&pso.digest(file, &config)).as_deref(),
            Some("--solver")
        );
        let mut faster = config.clone();
        faster.params.v_max += 1.0;
        assert_eq!(
            plain.digest(file, &config).first_difference(&plain.digest(file, &faster)).as_deref(),
            Some("params.v_max")
        );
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

/// The radio's channel model on the command line: each flag overrides the config's `[comm]`
/// value of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Default, Args)]
pub struct CommArgs {
    /// Probability that a broadcast does not reach a listener, in [0, 1) ([comm] loss).
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub loss: Option<f64>,
    /// Fixed radio delay, s ([comm] delay).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub delay: Option<f64>,
    /// Extra radio delay drawn uniformly in [0, S] per broadcast and listener ([comm] jitter).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub jitter: Option<f64>,
    /// Losses come in runs of this many broadcasts on average ([comm] burst).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub burst: Option<f64>,
}

impl CommArgs {
    /// The config's channel with these flags over it, checked; the error names the flag (or the
    /// config's field, when a flag made it wrong).
    pub fn apply(&self, comm: &mut scenario::Comm) -> Result<(), String> {
        let set = |v: Option<f64>, into: &mut f64| {
            if let Some(v) = v {
                *into = v;
            }
        };
        set(self.loss, &mut comm.loss);
        set(self.delay, &mut comm.delay);
        set(self.jitter, &mut comm.jitter);
        if self.burst.is_some() {
            comm.burst = self.burst;
        }
        comm.check().map_err(|e| {
            let flagged = match e.field {
                "loss" => self.loss.is_some(),
                "delay" => self.delay.is_some(),
                "jitter" => self.jitter.is_some(),
                "burst" => self.burst.is_some(),
                _ => false,
            };
            if flagged {
                format!("--{} {}", e.field, e.why)
            } else {
                format!("[comm] {} = {} (with the --loss/--delay/--jitter/--burst given)", e.field, e.why)
            }
        })
    }

    /// The same flags, for a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in
            [("--loss", self.loss), ("--delay", self.delay), ("--jitter", self.jitter), ("--burst", self.burst)]
        {
            if let Some(v) = v {
                out.extend([name.to_string(), v.to_string()]);
            }
        }
        out
    }
}

/// What a run shows as it goes: `run.mcap` in the results folder, and the live view.
#[derive(Debug, Clone, Default, PartialEq, Eq, Args)]
pub struct ShowArgs {
    /// Serve the live view at ADDR (host:port; port 0 picks a free one) and print its URL.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_VIEW)]
    pub view: Option<String>,
    /// Do not write run.mcap.
    #[arg(long)]
    pub no_record: bool,
}

/// Where `--view` serves without an address.
pub const DEFAULT_VIEW: &str = "127.0.0.1:8080";

impl ShowArgs {
    /// The same choices as world-sim's arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(v) = &self.view {
            args.extend(["--view".to_string(), v.clone()]);
        }
        if self.no_record {
            args.push("--no-record".into());
        }
        args
    }
}
