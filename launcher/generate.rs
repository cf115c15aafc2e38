//! `launcher generate KIND --uavs N`: a commented mission config made to order (swap, grid,
//! forest, corridor, city, maze), valid and feasible by construction, on stdout or into a file.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use scenario::generate::{Kind, generate};

use crate::Failure;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    /// Antipodal swap on a circle (with --shell: on a sphere shell), all through the centre.
    Swap,
    /// An 8 m grid crossing 120 m to a shuffled 8 m grid.
    Grid,
    /// A line of UAVs through a random forest of cylinders at least 8 m apart.
    Forest,
    /// Two-way traffic in a street canyon, one lane each way.
    Corridor,
    /// A Manhattan grid of blocks of random size and height, street point to street point.
    City,
    /// A maze of walls under a ceiling, cell to cell.
    Maze,
}

#[derive(Debug, Args)]
pub struct GenerateArgs {
    pub kind: KindArg,
    /// How many UAVs.
    #[arg(long)]
    pub uavs: usize,
    /// Seed of every random choice (the forest, the grid's shuffle) and of the mission.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// With swap: on a sphere shell instead of a circle.
    #[arg(long)]
    pub shell: bool,
    /// Write the config here instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

impl KindArg {
    /// The generator's kind (`shell` only for a swap).
    pub fn kind(self, shell: bool) -> Kind {
        match self {
            KindArg::Swap => Kind::Swap { shell },
            KindArg::Grid => Kind::Grid,
            KindArg::Forest => Kind::Forest,
            KindArg::Corridor => Kind::Corridor,
            KindArg::City => Kind::City,
            KindArg::Maze => Kind::Maze,
        }
    }
}

pub fn run(a: &GenerateArgs) -> Result<(), Failure> {
    if a.shell && a.kind != KindArg::Swap {
        return Err(Failure::Usage("--shell: only a swap has a shell".into()));
    }
    let kind = a.kind.kind(a.shell);
    let text = generate(kind, a.uavs, a.seed).map_err(|e| match e {
        scenario::generate::GenerateError::Count { .. } => Failure::Usage(e.to_string()),
        other => Failure::Other(other.into()),
    })?;
    match &a.out {
        Some(path) => {
            std::fs::write(path, &text).map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))
        }
        None => crate::emit(&text),
    }
}
