//! `launcher router [-l ENDPOINT] [-e ENDPOINT] [-c FILE]`: a Zenoh router for a network with no
//! world-sim in it (agents flying vehicles over MAVLink connect to it), until Ctrl-C or SIGTERM.

use clap::Args;
use zenoh::Wait as _;

use crate::Failure;

#[derive(Debug, Args)]
pub struct RouterArgs {
    #[command(flatten)]
    pub zenoh: app::net::ZenohArgs,
}

pub fn run(a: &RouterArgs) -> Result<(), Failure> {
    let link = a.zenoh.link(app::net::Mode::Router).map_err(|e| Failure::Usage(format!("{e:#}")))?;
    if link.mode != app::net::Mode::Router {
        return Err(Failure::Usage(format!("-m {:?}: `launcher router` runs a router", link.mode)));
    }
    // Zenoh's own default (every interface, port 7447) is not a choice to make silently.
    if a.zenoh.listen.is_empty() && a.zenoh.zenoh_config.is_none() {
        return Err(Failure::Usage(
            "no endpoint to listen on: give -l tls/0.0.0.0:7447 (or -c certs/router.json5 from `launcher certs`)"
                .into(),
        ));
    }
    let config = a.zenoh.config(app::net::Mode::Router).map_err(|e| Failure::Usage(format!("{e:#}")))?;
    let session = zenoh::open(config).wait().map_err(|e| {
        Failure::Other(anyhow::anyhow!("opening the router ({link}): {}", app::log::strip_build_paths(&e.to_string())))
    })?;
    tracing::info!("{link}; until Ctrl-C");
    // One line on stdout once it listens: a script (or a test) starts the agents on it.
    crate::emit(&format!("listening on {}\n", link.listen.join(", ")))?;
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
        Ok::<(), std::io::Error>(())
    })?;
    let _ = session.close().wait();
    Ok(())
}
