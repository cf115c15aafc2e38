//! The programs' shared start: a multi-thread runtime (zenoh needs one), command-line parsing with
//! the project's exit codes, and loading a mission config with an error that names the file.
//!
//! Exit codes: 0 success, 1 a failure while running, 2 bad usage or input (printed as one line).

use std::future::Future;
use std::path::Path;
use std::process::ExitCode;

use scenario::{ConfigError, Mission};

/// The exit code of a usage or input error.
pub const USAGE: u8 = 2;

/// Zenoh's runtimes when the user sets none (`ZENOH_RUNTIME`): every one handed over to `app`
/// with one worker, so a message read wakes no second thread of Zenoh's, and one written none
/// either. With the loops on it (`run_main`), a grid100 run as processes switches threads a
/// sixth as often (BENCHMARKS.md, "One thread per message").
pub const ZENOH_RUNTIME: &str =
    "(rx: (handover: app), tx: (handover: app), acc: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// The same for a router (world-sim), but for a thread of its own that writes its links. A
/// router pushes what it reads into its other links' queues, and a push into a full queue waits
/// on the thread that pushes (Zenoh's congestion control `Block`): were that thread also the one
/// that empties the queues, it would wait out Zenoh's `wait_before_close` (5 s) and then close the
/// link. A client flooding the router with blocking puts closed every agent's link so; with the
/// writer apart it is refused message by message (`tests/replay.rs`).
pub const ROUTER_RUNTIME: &str = "(rx: (handover: app), tx: (worker_threads: 1), acc: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// What a program is on the Zenoh network, which decides its runtimes by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// An agent: it writes only its own messages ([`ZENOH_RUNTIME`]).
    Client,
    /// World-sim: it forwards others' messages too ([`ROUTER_RUNTIME`]).
    Router,
}

/// Starts the logs for `prog` (`crate::log`), then runs `body` as a task on Zenoh's runtime
/// (the one `role` takes, unless `ZENOH_RUNTIME` is set), beside the tasks that read its links
/// (and a client's that write them), so a message that arrives wakes no other thread. The body
/// holds Zenoh's worker while it computes: anything long (files, figures) goes through
/// `tokio::task::block_in_place`. An error is logged as `prog: error: ...` with exit 1.
pub fn run_main<F>(prog: &str, role: Role, verbosity: crate::log::Verbosity, body: F) -> ExitCode
where
    F: Future<Output = anyhow::Result<ExitCode>> + Send + 'static,
{
    if std::env::var_os(zenoh_runtime::ZENOH_RUNTIME_ENV).is_none() {
        // SAFETY: the first thing the program does, before any thread exists to read the
        // environment; Zenoh reads it when its runtimes first start, later.
        let value = match role {
            Role::Client => ZENOH_RUNTIME,
            Role::Router => ROUTER_RUNTIME,
        };
        unsafe { std::env::set_var(zenoh_runtime::ZENOH_RUNTIME_ENV, value) };
    } else if let Err(e) = check_zenoh_runtime_env() {
        // Zenoh would panic on a value it cannot parse; say what is wrong instead.
        crate::log::init(prog, verbosity);
        tracing::error!("{e}");
        return ExitCode::from(USAGE);
    }
    crate::log::init(prog, verbosity);
    // Only waits for the body; Zenoh needs a multi-thread runtime around its calls.
    let runtime = match tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            tracing::error!("starting the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(async {
        zenoh_runtime::ZRuntime::Application.spawn(body).await.unwrap_or_else(|e| Err(anyhow::anyhow!("{e}")))
    });
    match result {
        Ok(code) => code,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

/// What Zenoh 1.10 reads from `ZENOH_RUNTIME` (RON, `zenoh_runtime`'s `AbstractRuntimeParam`),
/// mirrored so that a value it would panic on is refused with a message.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct AbstractRuntimeParam {
    #[serde(default)]
    app: Option<zenoh_runtime::RuntimeParam>,
    #[serde(default)]
    acc: Option<zenoh_runtime::RuntimeParam>,
    #[serde(default)]
    tx: Option<zenoh_runtime::RuntimeParam>,
    #[serde(default)]
    rx: Option<zenoh_runtime::RuntimeParam>,
    #[serde(default)]
    net: Option<zenoh_runtime::RuntimeParam>,
}

/// Whether Zenoh can start its runtimes from `value`, a `ZENOH_RUNTIME` setting: it parses as
/// Zenoh parses it, and every worker count is at least one.
pub fn check_zenoh_runtime(value: &str) -> Result<(), String> {
    let parsed = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<AbstractRuntimeParam>(value)
        .map_err(|e| format!("{value:?} is not Zenoh's runtime setting: {e} (e.g. '(app: (worker_threads: 2))')"))?;
    let named = [("app", parsed.app), ("acc", parsed.acc), ("tx", parsed.tx), ("rx", parsed.rx), ("net", parsed.net)];
    for (name, p) in named {
        if let Some(p) = p
            && (p.worker_threads == 0 || p.max_blocking_threads == 0)
        {
            return Err(format!("{value:?}: {name} needs at least one worker and one blocking thread"));
        }
    }
    Ok(())
}

/// The user's `ZENOH_RUNTIME`, if set, checked as [`check_zenoh_runtime`] does; the error names it.
pub fn check_zenoh_runtime_env() -> Result<(), String> {
    match std::env::var(zenoh_runtime::ZENOH_RUNTIME_ENV) {
        Err(std::env::VarError::NotPresent) => Ok(()),
        theirs => theirs
            .map_err(|e| e.to_string())
            .and_then(|v| check_zenoh_runtime(&v))
            .map_err(|e| format!("{}: {e}", zenoh_runtime::ZENOH_RUNTIME_ENV)),
    }
}

/// What `--version` prints after the program's name: the release, and the two contracts a
/// program on another machine must share with it (the wire protocol and the results schema).
pub fn version() -> &'static str {
    static LINE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    LINE.get_or_init(|| {
        format!(
            "{} (protocol {}, results schema {})",
            env!("CARGO_PKG_VERSION"),
            proto::PROTOCOL_VERSION,
            results::SCHEMA_VERSION
        )
    })
}

/// Parses the command line; help and version exit 0, usage errors print one line and exit 2.
pub fn parse<T: clap::Parser>() -> Result<T, ExitCode> {
    T::try_parse().map_err(exit_for_clap_error)
}

/// Help and version go to stdout with status 0; every other clap error becomes one line and status 2.
pub fn exit_for_clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            ExitCode::SUCCESS
        }
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::from(USAGE)
        }
        _ => {
            eprintln!("{} (see --help)", one_line(&e.render().to_string()));
            ExitCode::from(USAGE)
        }
    }
}

/// clap's message up to its first blank line, folded onto one line.
fn one_line(rendered: &str) -> String {
    rendered.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect::<Vec<_>>().join(" ")
}

/// Why a mission config cannot be flown: it cannot be read, or it is invalid (located in the file).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{file}: cannot read the config: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("{0}")]
    Invalid(#[from] ConfigError),
}

/// Reads and validates a mission config; the error names the file (and line, column and field).
pub fn load_mission(path: &Path) -> Result<Mission, LoadError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| LoadError::Read { file: file.clone(), source })?;
    Ok(Mission::from_toml(&file, &text)?)
}

/// The mission config, or its error logged and exit 2.
pub fn mission_or_exit(path: &Path) -> Result<Mission, ExitCode> {
    load_mission(path).map_err(|e| {
        tracing::error!("{e}");
        ExitCode::from(USAGE)
    })
}

/// The mission's Zenoh keys, or the `--mission-id` error printed and exit 2.
pub fn keys_or_exit(mission_id: &str) -> Result<proto::Keys, ExitCode> {
    proto::Keys::new(mission_id).map_err(|e| {
        tracing::error!("--mission-id: {e}");
        ExitCode::from(USAGE)
    })
}

/// Sizes the thread pool the simulation's parallel parts run on (`--threads N`: the in-process
/// runner's planners, the vehicles of a physics step); by default one thread per core. The
/// results never depend on it.
pub fn use_threads(threads: Option<usize>) -> Result<(), String> {
    let Some(n) = threads else { return Ok(()) };
    if n == 0 || n > 1024 {
        return Err(format!("--threads {n}: choose 1 to 1024"));
    }
    rayon::ThreadPoolBuilder::new().num_threads(n).build_global().map_err(|e| format!("--threads {n}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_runtime_settings_are_checked_as_zenoh_parses_them() {
        assert_eq!(check_zenoh_runtime(ZENOH_RUNTIME), Ok(()));
        assert_eq!(check_zenoh_runtime(ROUTER_RUNTIME), Ok(()));
        assert_eq!(check_zenoh_runtime("()"), Ok(()));
        assert_eq!(check_zenoh_runtime("(app: (worker_threads: 2))"), Ok(()));
        assert_eq!(check_zenoh_runtime("AbstractRuntimeParam(rx: (handover: app))"), Ok(()));
        for bad in
            ["garbage", "(app: (workers: 2))", "(gpu: ())", "(rx: (handover: disk))", "(app: (worker_threads: -1))"]
        {
            let e = check_zenoh_runtime(bad).unwrap_err();
            assert!(e.contains("is not Zenoh's runtime setting") && e.contains(bad), "{bad}: {e}");
        }
        let e = check_zenoh_runtime("(tx: (worker_threads: 0))").unwrap_err();
        assert!(e.contains("tx needs at least one worker"), "{e}");
    }

    #[test]
    fn folding() {
        let text = "error: the following required arguments were not provided:\n  --T <SECONDS>\n\nUsage: x\n";
        assert_eq!(one_line(text), "error: the following required arguments were not provided: --T <SECONDS>");
    }
}
