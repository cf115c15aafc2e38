//! Development credentials for a secure run: a CA, a certificate per program (world-sim's names
//! the hosts it is reached by, each agent's is `uav-<id>`), and each program's Zenoh json5
//! config: mutual TLS, scouting off, agents as clients of world-sim's router, and on the router
//! an access control list under which each UAV may put only on its own keys.
//!
//! World-sim is the router, so only it publishes on `sense/*` and `control`: no remote session
//! is allowed to. Access control is enforced by the router on its links; peers that link to
//! each other directly would bypass it (zenoh issue 2137), which is why agents are clients.

use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose,
};
use serde::Serialize;

/// Why credentials could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SecureError {
    #[error("--host {0:?}: not a host name or IP address a certificate can name")]
    Host(String),
    #[error("generating a certificate: {0}")]
    Certificate(#[from] rcgen::Error),
    #[error("writing {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("--site: UAV {0} is at two sites")]
    TwoSites(u32),
    #[error("--site: UAV {uav} is not one of the {uavs} UAVs (--uavs {uavs})")]
    UnknownUav { uav: u32, uavs: usize },
    #[error("--site: UAV {0} is at no site (with --site, every UAV's agent is at one)")]
    NoSite(u32),
}

impl SecureError {
    /// A mistake in what was asked (exit 2), not a failure to make or write the files.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            SecureError::Host(_) | SecureError::TwoSites(_) | SecureError::UnknownUav { .. } | SecureError::NoSite(_)
        )
    }
}

/// A machine with a router of its own and the agents that fly from it (`launcher certs --site`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Site {
    /// The name (or address) its router is reached by, from the other sites and its agents.
    pub host: String,
    /// Its router's TLS port, when not the plan's (two sites on one machine).
    pub port: Option<u16>,
    pub uavs: Vec<u32>,
}

impl Site {
    /// Its router's TLS port: its own, or `default` (the plan's).
    pub fn port_or(&self, default: u16) -> u16 {
        self.port.unwrap_or(default)
    }
}

/// One file of a credentials folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CredentialFile {
    pub name: String,
    pub contents: String,
    /// A private key: readable by its owner only.
    pub secret: bool,
}

/// What to make.
#[derive(Debug, Clone)]
pub struct Plan<'a> {
    /// Where the files will be: the configs name the certificates by these paths.
    pub dir: &'a Path,
    pub uavs: &'a [u32],
    /// The names world-sim is reached by (its certificate names them all, with localhost and
    /// 127.0.0.1); the first is the one the agents' configs connect to.
    pub hosts: &'a [String],
    pub port: u16,
    /// Machines with a router each, linked to one another: site k gets `router-<k>.json5`, and
    /// its agents' configs connect to its router (none: every agent connects to world-sim's).
    pub sites: &'a [Site],
}

/// The key expressions of every mission (`tauswarm/<mission>/...`).
fn key(rest: &str) -> String {
    format!("tauswarm/*/{rest}")
}

#[derive(Debug, Serialize)]
struct Rule {
    id: String,
    messages: Vec<&'static str>,
    flows: Vec<&'static str>,
    permission: &'static str,
    key_exprs: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Subject {
    id: String,
    cert_common_names: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Policy {
    id: String,
    rules: Vec<String>,
    subjects: Vec<String>,
}

#[derive(Debug, Serialize)]
struct AccessControl {
    enabled: bool,
    default_permission: &'static str,
    rules: Vec<Rule>,
    subjects: Vec<Subject>,
    policies: Vec<Policy>,
}

#[derive(Debug, Default, Serialize)]
struct Tls {
    root_ca_certificate: String,
    enable_mtls: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    listen_private_key: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    listen_certificate: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    connect_private_key: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    connect_certificate: Option<String>,
    verify_name_on_connect: bool,
}

#[derive(Debug, Serialize)]
struct Link {
    protocols: Vec<&'static str>,
    tls: Tls,
}

#[derive(Debug, Serialize)]
struct Transport {
    link: Link,
}

#[derive(Debug, Serialize)]
struct Endpoints {
    endpoints: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Multicast {
    enabled: bool,
}

#[derive(Debug, Serialize)]
struct Scouting {
    multicast: Multicast,
}

/// The part of a Zenoh config this module writes (Zenoh fills in the rest with its defaults).
#[derive(Debug, Serialize)]
struct ZenohConfig {
    mode: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    listen: Option<Endpoints>,
    #[serde(skip_serializing_if = "Option::is_none")]
    connect: Option<Endpoints>,
    scouting: Scouting,
    transport: Transport,
    #[serde(skip_serializing_if = "Option::is_none")]
    access_control: Option<AccessControl>,
}

/// The rules under which UAV `id`'s agent may talk to the router: put on its own `done` and
/// `alive` keys and on its own id in any cell (`plan/<x>/<y>/<z>/<id>`), hear what it needs
/// (its `sense`, which names what its radio heard, every cell, as a radio's broadcast reaches
/// any receiver, `control`, world-sim's liveliness and whether its own UAV already has an agent,
/// and the other agents' liveliness, which an agent flying over MAVLink watches for its gone
/// neighbours), and nothing else.
fn uav_rules(id: u32) -> Vec<Rule> {
    let rule = |what: &str, messages: Vec<&'static str>, flow: &'static str, keys: Vec<String>| Rule {
        id: format!("uav-{id}-{what}"),
        messages,
        flows: vec![flow],
        permission: "allow",
        key_exprs: keys,
    };
    let own = vec![key(&format!("done/{id}")), key(&format!("plan/*/*/*/{id}"))];
    let cells = key("plan/*/*/*/*");
    let hears = vec![key(&format!("sense/{id}")), key("control"), cells.clone()];
    vec![
        rule("says", vec!["put"], "ingress", own),
        rule("lives", vec!["liveliness_token"], "ingress", vec![key(&format!("alive/{id}"))]),
        rule("listens", vec!["declare_subscriber"], "ingress", hears.clone()),
        rule("watches", vec!["declare_liveliness_subscriber"], "ingress", vec![key("alive/*")]),
        rule("asks", vec!["liveliness_query"], "ingress", vec![key("alive/*")]),
        rule("hears", vec!["put"], "egress", hears),
        rule("sees", vec!["liveliness_token", "reply"], "egress", vec![key("alive/*")]),
        // The router tells the agent who listens to its keys, so that its publisher sends: the
        // subscription is world-sim's `done/*`, wider than its own key.
        rule("is-heard", vec!["declare_subscriber"], "egress", vec![key("done/*"), cells]),
    ]
}

/// Everything, both ways, on every mission's keys: what a router forwards to a router it links
/// to (each enforces its own agents' rules on their links, so a router need not again).
fn router_rule() -> Rule {
    Rule {
        id: "routers-forward".into(),
        messages: vec![
            "put",
            "delete",
            "declare_subscriber",
            "query",
            "reply",
            "declare_queryable",
            "liveliness_token",
            "declare_liveliness_subscriber",
            "liveliness_query",
        ],
        flows: vec!["ingress", "egress"],
        permission: "allow",
        key_exprs: vec!["tauswarm/**".into()],
    }
}

/// Each UAV's rules for its own certificate, and with `routers`, the forwarding rule for theirs.
fn acl(uavs: &[u32], routers: &[String]) -> AccessControl {
    let mut control = AccessControl {
        enabled: true,
        default_permission: "deny",
        rules: uavs.iter().flat_map(|&id| uav_rules(id)).collect(),
        subjects: uavs
            .iter()
            .map(|&id| Subject { id: format!("uav-{id}"), cert_common_names: vec![format!("uav-{id}")] })
            .collect(),
        policies: uavs
            .iter()
            .map(|&id| Policy {
                id: format!("uav-{id}"),
                rules: uav_rules(id).into_iter().map(|r| r.id).collect(),
                subjects: vec![format!("uav-{id}")],
            })
            .collect(),
    };
    if !routers.is_empty() {
        let rule = router_rule();
        control.subjects.push(Subject { id: "routers".into(), cert_common_names: routers.to_vec() });
        control.policies.push(Policy {
            id: "routers".into(),
            rules: vec![rule.id.clone()],
            subjects: vec!["routers".into()],
        });
        control.rules.push(rule);
    }
    control
}

/// `names` and, unless there already, localhost and 127.0.0.1: what a server certificate names.
fn with_loopback(mut names: Vec<String>) -> Vec<String> {
    for local in ["localhost", "127.0.0.1"] {
        if !names.iter().any(|n| n == local) {
            names.push(local.to_string());
        }
    }
    names
}

/// An IP address, or a DNS name: dot-separated labels of letters, digits and inner hyphens.
fn is_host(name: &str) -> bool {
    if name.parse::<std::net::IpAddr>().is_ok() {
        return true;
    }
    let label = |l: &str| {
        (1..=63).contains(&l.len())
            && l.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
            && !l.starts_with('-')
            && !l.ends_with('-')
    };
    name.len() <= 253 && name.split('.').all(label)
}

fn json(config: &ZenohConfig) -> String {
    // Plain data always serializes; JSON is valid json5.
    serde_json::to_string_pretty(config).unwrap_or_default() + "\n"
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// Which end of the TLS link a program is.
#[derive(Debug, Clone, Copy)]
enum Side {
    Listens,
    Connects,
}

/// Mutual TLS with the certificate `<name>.pem` and key `<name>-key.pem` in `dir`.
fn mutual_tls(ca: &str, side: Side, dir: &Path, name: &str) -> Transport {
    let (cert, key) = (Some(path(dir, &format!("{name}.pem"))), Some(path(dir, &format!("{name}-key.pem"))));
    let tls =
        Tls { root_ca_certificate: ca.to_string(), enable_mtls: true, verify_name_on_connect: true, ..Tls::default() };
    let tls = match side {
        Side::Listens => Tls { listen_certificate: cert, listen_private_key: key, ..tls },
        Side::Connects => Tls { connect_certificate: cert, connect_private_key: key, ..tls },
    };
    Transport { link: Link { protocols: vec!["tls"], tls } }
}

/// The CA, world-sim's and every agent's certificate and key, and their Zenoh configs.
pub fn generate(plan: &Plan<'_>) -> Result<Vec<CredentialFile>, SecureError> {
    let mut out = Vec::new();
    let mut file = |name: String, contents: String, secret: bool| out.push(CredentialFile { name, contents, secret });
    let ca_key = KeyPair::generate()?;
    let mut ca_params = CertificateParams::new(Vec::<String>::new())?;
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca_params.distinguished_name.push(DnType::CommonName, "tauswarm development CA");
    ca_params.key_usages =
        vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    let ca_cert = ca_params.self_signed(&ca_key)?;
    file("ca.pem".into(), ca_cert.pem(), false);
    file("ca-key.pem".into(), ca_key.serialize_pem(), true);
    let issuer = Issuer::new(ca_params, ca_key);
    let leaf = |common_name: &str,
                names: Vec<String>,
                usages: Vec<ExtendedKeyUsagePurpose>|
     -> Result<(String, String), SecureError> {
        let key = KeyPair::generate()?;
        let mut params = CertificateParams::new(names)?;
        params.distinguished_name.push(DnType::CommonName, common_name);
        params.use_authority_key_identifier_extension = true;
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        params.extended_key_usages = usages;
        Ok((params.signed_by(&key, &issuer)?.pem(), key.serialize_pem()))
    };
    let names = with_loopback(plan.hosts.to_vec());
    if let Some(bad) = names.iter().find(|n| !is_host(n)) {
        return Err(SecureError::Host(bad.clone()));
    }
    let (cert, key) = leaf("world-sim", names, vec![ExtendedKeyUsagePurpose::ServerAuth])?;
    file("world-sim.pem".into(), cert, false);
    file("world-sim-key.pem".into(), key, true);
    let ca = path(plan.dir, "ca.pem");
    let scouting = || Scouting { multicast: Multicast { enabled: false } };
    let router = json(&ZenohConfig {
        mode: "router",
        listen: Some(Endpoints { endpoints: vec![format!("tls/0.0.0.0:{}", plan.port)] }),
        connect: None,
        scouting: scouting(),
        transport: mutual_tls(&ca, Side::Listens, plan.dir, "world-sim"),
        access_control: Some(acl(plan.uavs, &[])),
    });
    // The same router for a network with no world-sim (`launcher router`: agents flying vehicles
    // over MAVLink), on the same server certificate, which names the hosts.
    file("router.json5".into(), router.clone(), false);
    file("world-sim.json5".into(), router, false);
    let host = plan.hosts.first().map_or("localhost", String::as_str);
    // Which site each UAV's agent is at, checked: one site each, and every UAV at one.
    let mut site_of: Vec<Option<usize>> = vec![None; plan.uavs.len()];
    for (k, site) in plan.sites.iter().enumerate() {
        if !is_host(&site.host) {
            return Err(SecureError::Host(site.host.clone()));
        }
        for &id in &site.uavs {
            let i = plan
                .uavs
                .iter()
                .position(|&u| u == id)
                .ok_or(SecureError::UnknownUav { uav: id, uavs: plan.uavs.len() })?;
            if site_of[i].replace(k).is_some() {
                return Err(SecureError::TwoSites(id));
            }
        }
    }
    if !plan.sites.is_empty()
        && let Some(i) = site_of.iter().position(Option::is_none)
    {
        return Err(SecureError::NoSite(plan.uavs[i]));
    }
    // A router per site, on a certificate that names its host (and serves and connects, as a
    // router links to the others), linked to every site before it: a mesh of links.
    let router_names: Vec<String> = (1..=plan.sites.len()).map(|k| format!("router-{k}")).collect();
    for (k, site) in plan.sites.iter().enumerate() {
        let name = &router_names[k];
        let (cert, key) = leaf(
            name,
            with_loopback(vec![site.host.clone()]),
            vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth],
        )?;
        file(format!("{name}.pem"), cert, false);
        file(format!("{name}-key.pem"), key, true);
        let others: Vec<String> = router_names.iter().filter(|n| *n != name).cloned().collect();
        let mut transport = mutual_tls(&ca, Side::Listens, plan.dir, name);
        // The same certificate and key for the links it opens to the earlier sites.
        transport.link.tls.connect_certificate = transport.link.tls.listen_certificate.clone();
        transport.link.tls.connect_private_key = transport.link.tls.listen_private_key.clone();
        let earlier: Vec<String> =
            plan.sites[..k].iter().map(|s| format!("tls/{}:{}", s.host, s.port_or(plan.port))).collect();
        file(
            format!("{name}.json5"),
            json(&ZenohConfig {
                mode: "router",
                listen: Some(Endpoints { endpoints: vec![format!("tls/0.0.0.0:{}", site.port_or(plan.port))] }),
                connect: if earlier.is_empty() { None } else { Some(Endpoints { endpoints: earlier }) },
                scouting: scouting(),
                transport,
                access_control: Some(acl(plan.uavs, &others)),
            }),
            false,
        );
    }
    for (i, &id) in plan.uavs.iter().enumerate() {
        let (host, port) =
            site_of[i].map_or((host, plan.port), |k| (plan.sites[k].host.as_str(), plan.sites[k].port_or(plan.port)));
        let (cert, key) = leaf(&format!("uav-{id}"), Vec::new(), vec![ExtendedKeyUsagePurpose::ClientAuth])?;
        file(format!("uav-{id}.pem"), cert, false);
        file(format!("uav-{id}-key.pem"), key, true);
        file(
            format!("agent-{id}.json5"),
            json(&ZenohConfig {
                mode: "client",
                listen: None,
                connect: Some(Endpoints { endpoints: vec![format!("tls/{host}:{port}")] }),
                scouting: scouting(),
                transport: mutual_tls(&ca, Side::Connects, plan.dir, &format!("uav-{id}")),
                access_control: None,
            }),
            false,
        );
    }
    Ok(out)
}

/// Writes the files into `dir` (created), private keys readable by their owner only.
pub fn write(dir: &Path, files: &[CredentialFile]) -> Result<(), SecureError> {
    let err = |path: PathBuf| move |source| SecureError::Write { path, source };
    std::fs::create_dir_all(dir).map_err(err(dir.to_path_buf()))?;
    for f in files {
        let p = dir.join(&f.name);
        std::fs::write(&p, &f.contents).map_err(err(p.clone()))?;
        if f.secret {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).map_err(err(p.clone()))?;
        }
    }
    Ok(())
}
