//! The programs' boundary with the outside world: everything `launcher`, `world-sim` and `agent`
//! share that touches files, terminals, clocks or the network.
//!
//! - [`cli`]: the runtime, command-line parsing and exit codes, loading a mission config;
//! - [`choices`]: the planner and solver choices as the command lines spell them;
//! - [`door`]: every received payload decoded and gated, refusals logged once per sender;
//! - [`log`]: `tracing` events as plain lines, `RUST_LOG`, `-v`/`-q`, repeated warnings counted;
//! - [`net`]: Zenoh's flags, sessions, subscriptions forwarded into an event loop, publishers;
//! - [`recording`]: `run.mcap` written for Foxglove, and read back for replay;
//! - [`view`]: the live page and its websocket (also replay's);
//! - [`show`]: a run's recording and view fed its frames;
//! - [`clock`]: the wall clock the libraries are handed;
//! - [`secure`]: development certificates and the Zenoh configs of a secure run (mutual TLS,
//!   the router's access control);
//! - [`store`]: a results folder (`metrics.json`, `track.csv`, `plots/`) written and read back
//!   into the same types.
//!
//! It decides nothing: the libraries do, with what this crate hands them.

pub mod choices;
pub mod cli;
pub mod clock;
pub mod door;
pub mod log;
pub mod net;
pub mod recording;
pub mod secure;
pub mod show;
pub mod store;
pub mod usage;
pub mod view;
