//! `launcher certs DIR --uavs N [--host NAME]...`: a development CA, world-sim's and each
//! agent's certificate, and the Zenoh configs of a secure run (mutual TLS, access control).

use std::path::PathBuf;

use clap::Args;

use crate::Failure;

#[derive(Debug, Args)]
pub struct CertsArgs {
    /// Where to write the certificates, keys and configs (created).
    pub dir: PathBuf,
    /// Make certificates for UAVs 1 to N.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub uavs: u32,
    /// A name world-sim is reached by (repeat for several); the first is the one the agents'
    /// configs connect to. localhost and 127.0.0.1 are always named.
    #[arg(long = "host", value_name = "NAME")]
    pub hosts: Vec<String>,
    /// The TLS port of world-sim's router.
    #[arg(long, default_value_t = 7447)]
    pub port: u16,
    /// A machine with its own router and the agents flying from it, as IDS@HOST or IDS@HOST:PORT
    /// (IDS: `3`, `1-4` or `1,3-5`; PORT: its router's, default --port); repeat for each machine.
    /// Writes router-<k>.json5 for the k-th (it links to every earlier one), and each agent's
    /// config connects to its machine's router.
    #[arg(long = "site", value_name = "IDS@HOST[:PORT]", value_parser = parse_site)]
    pub sites: Vec<app::secure::Site>,
    /// Replace a CA already in DIR (every certificate it signed stops being trusted).
    #[arg(long)]
    pub force: bool,
}

/// `IDS@HOST[:PORT]`: the UAVs (`3`, `1-4`, `1,3-5`) whose agents fly from the machine reached as
/// HOST, its router on PORT (a host with more than one `:` is an IPv6 address, without a port).
fn parse_site(s: &str) -> Result<app::secure::Site, String> {
    let (ids, host) = s.split_once('@').ok_or_else(|| format!("{s:?}: expected IDS@HOST, e.g. 1-3@10.0.0.2"))?;
    let id = |x: &str| x.trim().parse::<u32>().map_err(|_| format!("{s:?}: {x:?} is not a UAV id"));
    let mut uavs = Vec::new();
    for part in ids.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (id(a)?, id(b)?);
                if a > b || b - a >= 10_000 {
                    return Err(format!("{s:?}: {part:?} is not a range of UAV ids"));
                }
                uavs.extend(a..=b);
            }
            None => uavs.push(id(part)?),
        }
    }
    let (host, port) = match host.split_once(':') {
        Some((h, p)) if !p.contains(':') => {
            let port = p.parse::<u16>().ok().filter(|&p| p > 0);
            (h, Some(port.ok_or_else(|| format!("{s:?}: {p:?} is not a port (1 to 65535)"))?))
        }
        _ => (host, None),
    };
    if host.is_empty() {
        return Err(format!("{s:?}: no host after @"));
    }
    Ok(app::secure::Site { host: host.to_string(), port, uavs })
}

pub fn run(a: &CertsArgs) -> Result<(), Failure> {
    let ca = a.dir.join("ca.pem");
    if ca.exists() && !a.force {
        return Err(Failure::Usage(format!(
            "{} holds a CA already; replacing it would untrust every certificate it signed (pass --force to replace it)",
            a.dir.display()
        )));
    }
    std::fs::create_dir_all(&a.dir).map_err(|e| Failure::Usage(format!("{}: {e}", a.dir.display())))?;
    // The configs name the files by absolute paths: they work from any working directory.
    let dir = a.dir.canonicalize().map_err(|e| Failure::Usage(format!("{}: {e}", a.dir.display())))?;
    let uavs: Vec<u32> = (1..=a.uavs).collect();
    let files = app::secure::generate(&app::secure::Plan {
        dir: &dir,
        uavs: &uavs,
        hosts: &a.hosts,
        port: a.port,
        sites: &a.sites,
    })
    .map_err(|e| if e.is_usage() { Failure::Usage(e.to_string()) } else { Failure::Other(e.into()) })?;
    app::secure::write(&dir, &files).map_err(|e| Failure::Other(e.into()))?;
    let host = a.hosts.first().map_or("localhost", String::as_str);
    crate::emit(&format!(
        "wrote {} files into {}: ca.pem (and ca-key.pem: keep it private), world-sim.pem, uav-1.pem .. uav-{}.pem \
         with their keys, world-sim.json5 (the router: TLS on port {}, access control), router.json5 (the same \
         router without world-sim, for `launcher router`) and agent-<id>.json5 (connects to tls/{host}:{}, or with --site to its site's router)\n\
         world-sim CONFIG --uavs N -c {}/world-sim.json5\n\
         agent --id ID CONFIG -c {}/agent-ID.json5\n",
        files.len(),
        dir.display(),
        a.uavs,
        a.port,
        a.port,
        dir.display(),
        dir.display()
    ))?;
    for (k, site) in a.sites.iter().enumerate() {
        let ids: Vec<String> = site.uavs.iter().map(u32::to_string).collect();
        crate::emit(&format!(
            "site {}: launcher router -c {}/router-{}.json5 on {} (TLS on port {}, linked to the sites before it); the agents of UAVs {} connect to it\n",
            k + 1,
            dir.display(),
            k + 1,
            site.host,
            site.port_or(a.port),
            ids.join(", ")
        ))?;
    }
    Ok(())
}
