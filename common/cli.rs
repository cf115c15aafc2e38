//! The programs' shared start: a multi-thread runtime (zenoh needs one), error printing, config loading.

use std::future::Future;
use std::path::Path;
use std::process::ExitCode;

/// Runs `body` on a multi-thread runtime; an error is printed as `prog: error: ...` with exit 1.
pub fn run_main<F: Future<Output = anyhow::Result<ExitCode>>>(prog: &str, threads: usize, body: F) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread().worker_threads(threads).enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{prog}: error: starting the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(body) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{prog}: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Parses the command line; help and version exit 0, usage errors 2.
pub fn parse<T: clap::Parser>() -> Result<T, ExitCode> {
    T::try_parse().map_err(|e| {
        let _ = e.print();
        ExitCode::from(if e.use_stderr() { 2 } else { 0 })
    })
}

/// The mission config, or its error printed as `prog: error: ...` and exit 2.
pub fn mission_or_exit(prog: &str, path: &Path) -> Result<scenario::Mission, ExitCode> {
    load_mission(path).map_err(|e| {
        eprintln!("{prog}: error: {e}");
        ExitCode::from(2)
    })
}

/// The mission's Zenoh keys, or the `--mission-id` error printed and exit 2.
pub fn keys_or_exit(prog: &str, mission_id: &str) -> Result<proto::Keys, ExitCode> {
    proto::Keys::new(mission_id).map_err(|e| {
        eprintln!("{prog}: error: --mission-id: {e}");
        ExitCode::from(2)
    })
}

/// Reads and validates a mission config; the error (printed by the caller, exit 2) names the file.
pub fn load_mission(path: &Path) -> Result<scenario::Mission, String> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{shown}: cannot read the config: {e}"))?;
    scenario::Mission::from_toml(&shown, &text).map_err(|e| e.to_string())
}
