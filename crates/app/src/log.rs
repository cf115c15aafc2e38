//! The programs' logs: `tracing` events on standard error, one plain line each
//! (`<prog>: <level>: <message> (<field>=<value> ...)`), filtered by `RUST_LOG` when it is set,
//! else by `-v` / `-q`; and `Repeats`, which lets a warning that comes again and again through at
//! its 1st, 10th, 100th, ... time with the count.

use std::collections::BTreeMap;
use std::fmt;

use clap::Args;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

/// How much a program says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Args)]
pub struct Verbosity {
    /// Say more: -v adds debug events, -vv trace (RUST_LOG, when set, decides instead).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Say only warnings and errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
}

impl Verbosity {
    /// The same flags, for a child process.
    pub fn to_args(&self) -> Vec<String> {
        if self.quiet { vec!["-q".into()] } else { (0..self.verbose).map(|_| "-v".to_string()).collect() }
    }

    fn level(&self) -> &'static str {
        match (self.quiet, self.verbose) {
            (true, _) => "warn",
            (false, 0) => "info",
            (false, 1) => "debug",
            (false, _) => "trace",
        }
    }
}

/// Installs the subscriber for program `prog`. The project's own events pass at the chosen level;
/// Zenoh's only from warnings up unless RUST_LOG says otherwise.
pub fn init(prog: &str, v: Verbosity) {
    let filter = match std::env::var("RUST_LOG") {
        Ok(spec) if !spec.trim().is_empty() => EnvFilter::new(spec),
        _ => EnvFilter::new(format!("warn,{}", own_targets(v.level()))),
    };
    let subscriber = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .event_format(Plain { prog: prog.to_string(), zenoh: std::sync::Mutex::new(Repeats::default()) })
        .finish();
    // A second call (tests calling main twice) keeps the first subscriber.
    let _ = tracing::subscriber::set_global_default(subscriber);
}

/// The crates whose events are the project's.
fn own_targets(level: &str) -> String {
    ["launcher", "world_sim", "agent", "app"].iter().map(|t| format!("{t}={level}")).collect::<Vec<_>>().join(",")
}

/// `prog: level: message (fields)`, the way the programs always wrote. Zenoh's own events lose
/// the source paths of the build they came from, and a repeated one (a retried connection)
/// shows at its 1st, 10th, 100th, ... time with the count.
struct Plain {
    prog: String,
    zenoh: std::sync::Mutex<Repeats>,
}

impl<S, N> FormatEvent<S, N> for Plain
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(&self, _: &FmtContext<'_, S, N>, mut w: Writer<'_>, event: &Event<'_>) -> fmt::Result {
        let level = match *event.metadata().level() {
            Level::ERROR => "error: ",
            Level::WARN => "warning: ",
            Level::INFO => "",
            Level::DEBUG => "debug: ",
            Level::TRACE => "trace: ",
        };
        let mut fields = Fields::default();
        event.record(&mut fields);
        if event.metadata().target().starts_with("zenoh") {
            fields.message = strip_build_paths(&fields.message);
            let key = format!("{level}{}", fields.message);
            let told = self.zenoh.lock().map_or(Some(1), |mut r| r.tell(&key));
            match told {
                None => return Ok(()),
                Some(1) => {}
                Some(n) => fields.message = format!("{} ({n} times so far)", fields.message),
            }
        }
        write!(w, "{}: {level}{}", self.prog, fields.message)?;
        if !fields.rest.is_empty() {
            write!(w, " ({})", fields.rest.join(" "))?;
        }
        writeln!(w)
    }
}

#[derive(Default)]
struct Fields {
    message: String,
    rest: Vec<String>,
}

impl Visit for Fields {
    fn record_f64(&mut self, field: &Field, value: f64) {
        self.rest.push(format!("{}={value:.3}", field.name()));
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message = value.to_string();
        } else {
            self.rest.push(format!("{}={value}", field.name()));
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            self.message = format!("{value:?}");
        } else {
            self.rest.push(format!("{}={value:?}", field.name()));
        }
    }
}

/// `text` without the ` at /path/to/file.rs:123.` locations Zenoh's errors carry: they name
/// the build machine's files, nothing a user can act on.
pub fn strip_build_paths(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(" at /") {
        let tail = &rest[at + 4..];
        // The location ends at `.rs:<line>`, then an optional full stop.
        let Some(rs) = tail.find(".rs:") else { break };
        let digits = tail[rs + 4..].chars().take_while(char::is_ascii_digit).count();
        if digits == 0 || tail[..rs].contains(char::is_whitespace) {
            out.push_str(&rest[..at + 4]);
            rest = tail;
            continue;
        }
        out.push_str(&rest[..at]);
        let mut end = rs + 4 + digits;
        if tail[end..].starts_with('.') {
            end += 1;
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

/// Counts a warning per key and says when to let it through: the 1st, 10th, 100th, ... time.
#[derive(Debug, Clone, Default)]
pub struct Repeats {
    seen: BTreeMap<String, u64>,
}

impl Repeats {
    /// The count so far when this occurrence should be logged, None when it should only count.
    pub fn tell(&mut self, key: &str) -> Option<u64> {
        let n = self.seen.entry(key.to_string()).or_insert(0);
        *n += 1;
        let mut p = 1;
        while p < *n {
            p *= 10;
        }
        (p == *n).then_some(*n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn build_paths_are_cut_from_zenoh_messages() {
        let zenoh = "Unable to connect to tcp/127.0.0.1:7447! Can not create a new TCP link bound to tcp/127.0.0.1:7447: \
            [127.0.0.1:7447: Connection refused (os error 111) at /root/.cargo/registry/src/x/zenoh-link-commons-1.10.2/src/tcp.rs:105.] \
            at /root/.cargo/registry/src/x/zenoh-link-commons-1.10.2/src/tcp.rs:133. at /r/zenoh-1.10.2/src/unicast.rs:287.";
        assert_eq!(
            strip_build_paths(zenoh),
            "Unable to connect to tcp/127.0.0.1:7447! Can not create a new TCP link bound to tcp/127.0.0.1:7447: \
            [127.0.0.1:7447: Connection refused (os error 111)]"
        );
        assert_eq!(strip_build_paths("timeout at /a/b/orchestrator.rs:1253"), "timeout");
        // Not a location: kept.
        assert_eq!(strip_build_paths("arrived at /tmp/run at last"), "arrived at /tmp/run at last");
        assert_eq!(strip_build_paths("files at /a b.rs:1"), "files at /a b.rs:1");
    }

    #[test]
    fn a_repeated_warning_is_told_at_powers_of_ten() {
        let mut r = Repeats::default();
        let told: Vec<u64> = (0..1500).filter_map(|_| r.tell("a")).collect();
        assert_eq!(told, vec![1, 10, 100, 1000]);
        assert_eq!(r.tell("b"), Some(1), "per key");
    }
}
