//! Every message on the wire, its versioned postcard encoding, the checks a receiver applies
//! before believing one, and the key expressions.
//!
//! A payload is two bytes of protocol version (little endian) followed by the
//! postcard encoding of an [`Envelope`]: the mission id, the sender, a sequence
//! number that only grows per sender, the simulated time the message is valid
//! for, and the [`Body`]. Decoding never panics: a short, foreign,
//! other-version or malformed payload is a [`DecodeError`] for the receiver to
//! count and drop. A well-formed one then passes a [`Gate`], which drops
//! replays, duplicates, mismatched ids and messages dated in the future.

use std::collections::BTreeMap;

use brain::{Broadcast, Outcome, Rejected, Sensed};
use planner::Rebroadcast;
pub use results::CellKeys;
use serde::{Deserialize, Serialize};

/// Bumped whenever a message changes shape (2: `Sense` carries `Sensed`, `Done` an `Outcome`;
/// 3: `Sensed` carries the bodies seen, outcomes the unresolved and unmet reports; 4: outcomes
/// carry the tick's time; 5: the DMPC's miss reasons; 6: every body travels in an `Envelope`;
/// 7: world-sim is the radio: a `Sense` carries the broadcasts heard, no agent puts on `plan/*`;
/// 8: a `Sense` says how to rebroadcast, the radio hands plans over and says who is gone;
/// 9: broadcasts go on cell keys, a `Sense` names them (`Heard`), `Fetch` and `Kept`;
/// 10: a plan may carry a route's chain, up to `planner::Plan::MAX_SEGMENTS` = 64 segments, which
/// a build of 9 refuses: the two must not fly together; 11: an unmet report says where, and
/// may say `stuck`; 12: a `Sense` says the radio's longest delay; 13: `Ready` carries the
/// mission's digest and the process's instance, world-sim may refuse an agent; 14: a plan may
/// switch, carrying the plan in force and the new one that waits out the radio's delay, which a
/// build of 13 refuses; an outcome says what the delay check did).
pub const PROTOCOL_VERSION: u16 = 14;

/// What one UAV senses at one lockstep instant, from world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sense {
    /// The instant's index.
    pub step: u64,
    /// The planner's input, as the in-process runner passes it.
    pub sensed: Sensed,
    /// The broadcasts this UAV's radio heard since the previous instant (the channel model
    /// decides which, and when: see `world::Radio`), in sender order: named where the sender put
    /// them on its cell key, carried whole otherwise.
    pub heard: Vec<Heard>,
    /// No later `Sense` names a broadcast sent before this time, s: older puts can be let go.
    pub named_since: f64,
    /// How the planner broadcasts its plan again on world-sim's radio (a lossy one needs the
    /// plan in force every sampling instant): the same as the in-process runner tells it.
    pub rebroadcast: Rebroadcast,
    /// The radio's longest delay, s (`[comm]` delay + jitter): the planner's judge of two plans
    /// made each without the other, the same as the in-process runner tells it.
    pub delay_bound: f64,
    /// The instant's plans are the last: the mission ends after this instant.
    pub last: bool,
}

/// One broadcast a UAV put on its cell key: the sender and the instant it is dated.
///
/// A sender broadcasts at most once an instant, so this names it; the receiver matches the
/// time bit for bit (both sides have it from the same `Sensed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Said {
    pub from: u32,
    pub t: f64,
}

impl Said {
    pub fn of(broadcast: &Broadcast) -> Said {
        Said { from: broadcast.sender(), t: broadcast.t() }
    }

    /// An exact key for maps: the time's bits.
    pub fn key(&self) -> (u32, u64) {
        (self.from, self.t.to_bits())
    }
}

/// One broadcast a `Sense` says the UAV heard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Heard {
    /// What the sender put on its cell key: the agent has it from its subscriptions, or fetches
    /// it from world-sim (`Fetch`).
    Said(Said),
    /// Carried whole: a plan the radio hands over (sent again, restamped), a `Gone` notice.
    Carried(Broadcast),
}

/// An agent's outcome of one instant, to world-sim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    pub id: u32,
    pub step: u64,
    /// Exactly what the in-process runner would apply; its broadcast goes on world-sim's radio.
    pub outcome: Outcome,
    /// What the agent did on the cell keys since its previous `Done`.
    pub keys: CellKeys,
}

/// An agent asks world-sim for broadcasts its `Sense` of instant `step` named that its
/// subscriptions did not bring (a cell it had not subscribed yet, a reordering).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fetch {
    pub id: u32,
    pub step: u64,
    pub wanted: Vec<Said>,
}

/// World-sim's answer to a `Fetch`: those of the wanted broadcasts it still keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Kept {
    pub step: u64,
    pub broadcasts: Vec<Broadcast>,
}

/// An agent is up and subscribed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ready {
    pub id: u32,
    pub pid: u32,
    /// This process among any others that say they are `id`: its stamp's first sequence number.
    pub instance: u64,
    /// The mission the agent loaded: world-sim flies only agents whose digest equals its own.
    pub mission: MissionDigest,
}

/// What a program loaded, hashed setting by setting, so that two programs can tell whether they
/// fly the same mission and, when not, name the first setting that differs.
///
/// FNV-1a (64 bits) over each setting's text: stable across builds and machines, and enough to
/// catch a copied older file or a mistyped flag (forgery is the ACL's business, not this one's).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissionDigest {
    /// The config file as the program was given it.
    pub file: String,
    /// Of every setting's path and digest, in order.
    pub whole: u64,
    pub settings: Vec<SettingDigest>,
}

/// One setting: where it is (`params.v_max`, `uav`, `--solver`) and the digest of its value.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SettingDigest {
    pub path: String,
    pub digest: u64,
}

impl MissionDigest {
    /// The digest of `settings` (path, value as text), read from `file`.
    pub fn of(file: &str, settings: &[(String, String)]) -> MissionDigest {
        let mut whole = Fnv::default();
        let settings = settings
            .iter()
            .map(|(path, text)| {
                let mut h = Fnv::default();
                h.eat(text.as_bytes());
                let digest = h.0;
                whole.eat(path.as_bytes());
                whole.eat(&digest.to_le_bytes());
                SettingDigest { path: path.clone(), digest }
            })
            .collect();
        MissionDigest { file: file.to_string(), whole: whole.0, settings }
    }

    /// Sixteen hex digits of the whole digest.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.whole)
    }

    /// The first of this digest's settings that `other` has with another value, or lacks; then
    /// the first `other` has that this one lacks. None when the two are the same.
    pub fn first_difference(&self, other: &MissionDigest) -> Option<String> {
        let theirs: BTreeMap<&str, u64> = other.settings.iter().map(|s| (s.path.as_str(), s.digest)).collect();
        let ours: BTreeMap<&str, u64> = self.settings.iter().map(|s| (s.path.as_str(), s.digest)).collect();
        self.settings
            .iter()
            .find(|s| theirs.get(s.path.as_str()) != Some(&s.digest))
            .or_else(|| other.settings.iter().find(|s| !ours.contains_key(s.path.as_str())))
            .map(|s| s.path.clone())
    }
}

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn eat(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// World-sim to everyone.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// Start flying: every expected agent is ready.
    Start,
    /// The mission is over (completed, or stopped for `reason`): leave.
    Shutdown { reason: String },
    /// The agent process `instance` of UAV `uav` is not flown, for `why` (another mission, or
    /// the UAV already has a live agent): it leaves with an error; every other agent ignores it.
    Refused { uav: u32, instance: u64, why: String },
}

/// Every message body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Body {
    Sense(Sense),
    Done(Done),
    Ready(Ready),
    Control(Control),
    /// A plan or a DMPC prediction, on the sender's cell key.
    Say(Broadcast),
    Fetch(Fetch),
    Kept(Kept),
}

/// Why a payload was dropped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("payload of {0} bytes is too short for a tauswarm message")]
    Short(usize),
    #[error("protocol version {got}, this build speaks {PROTOCOL_VERSION}")]
    Version { got: u16 },
    #[error("malformed payload: {0}")]
    Malformed(String),
}

/// Who sent a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Sender {
    World,
    Uav(u32),
}

impl std::fmt::Display for Sender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Sender::World => f.write_str("world-sim"),
            Sender::Uav(id) => write!(f, "UAV {id}"),
        }
    }
}

/// What every payload carries around its body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// The mission id that names the keys.
    pub mission: String,
    pub sender: Sender,
    /// Strictly increasing over every message the sender sends, on every key.
    pub seq: u64,
    /// The simulated time the message is valid for, s.
    pub t: f64,
    pub body: Body,
}

pub fn encode(envelope: &Envelope) -> Vec<u8> {
    let mut out = PROTOCOL_VERSION.to_le_bytes().to_vec();
    // Serializing plain data into a Vec cannot fail.
    out.extend(postcard::to_stdvec(envelope).unwrap_or_default());
    out
}

pub fn decode(bytes: &[u8]) -> Result<Envelope, DecodeError> {
    let Some((head, rest)) = bytes.split_first_chunk::<2>() else { return Err(DecodeError::Short(bytes.len())) };
    let got = u16::from_le_bytes(*head);
    if got != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got });
    }
    let (envelope, tail) =
        postcard::take_from_bytes::<Envelope>(rest).map_err(|e| DecodeError::Malformed(e.to_string()))?;
    if !tail.is_empty() {
        return Err(DecodeError::Malformed(format!("{} trailing bytes", tail.len())));
    }
    Ok(envelope)
}

/// A sender's side: seals each body with the mission, the sender and the next sequence number.
#[derive(Debug, Clone)]
pub struct Stamp {
    mission: String,
    sender: Sender,
    next: u64,
}

impl Stamp {
    /// `first` is the first sequence number. A restarted sender must start above the numbers it
    /// used before, or its messages are stale: the programs start from the wall clock's
    /// microseconds.
    pub fn new(mission: &str, sender: Sender, first: u64) -> Stamp {
        Stamp { mission: mission.to_string(), sender, next: first }
    }

    pub fn seal(&mut self, t: f64, body: Body) -> Vec<u8> {
        let seq = self.next;
        self.next = self.next.saturating_add(1);
        encode(&Envelope { mission: self.mission.clone(), sender: self.sender, seq, t, body })
    }
}

/// The key a message arrived on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    /// `sense/<uav>`: world-sim to one agent.
    Sense,
    /// `done/<uav>`: one agent to world-sim.
    Done,
    /// `control`: world-sim to everyone.
    Control,
    /// `plan/<x>/<y>/<z>/<uav>`: one UAV to those subscribed to its cell.
    Plan,
    /// The same keys heard directly, with no world-sim naming what was heard (agents flying
    /// vehicles over MAVLink): a sender's plans and its `Ready` before the start, in its order.
    Radio,
}

impl Channel {
    /// Who may send on this channel's key, given the UAV id the key ends in.
    fn owner(self, key_uav: Option<u32>) -> Option<Sender> {
        match self {
            Channel::Sense | Channel::Control => Some(Sender::World),
            Channel::Done | Channel::Plan | Channel::Radio => key_uav.map(Sender::Uav),
        }
    }

    /// The bodies that belong on this channel, and the UAV id a body names (if any).
    fn carries(self, body: &Body) -> Option<Option<u32>> {
        match (self, body) {
            (Channel::Sense, Body::Sense(_) | Body::Kept(_)) | (Channel::Control, Body::Control(_)) => Some(None),
            (Channel::Done, Body::Done(d)) => Some(Some(d.id)),
            (Channel::Done, Body::Ready(r)) => Some(Some(r.id)),
            (Channel::Done, Body::Fetch(f)) => Some(Some(f.id)),
            // Nobody says another is gone: that is the network's liveliness, through world-sim.
            (Channel::Plan | Channel::Radio, Body::Say(b @ (Broadcast::Plan(_) | Broadcast::Prediction(_)))) => {
                Some(Some(b.sender()))
            }
            (Channel::Radio, Body::Ready(r)) => Some(Some(r.id)),
            _ => None,
        }
    }
}

/// Why a well-formed message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, thiserror::Error)]
pub enum Reject {
    #[error("stale (older than the last message taken from this sender)")]
    Stale,
    #[error("duplicate (the same sequence number as the last message taken)")]
    Duplicate,
    #[error("mismatched (another mission, or a sender other than the key's)")]
    Mismatched,
    #[error("dated in the future")]
    Future,
}

impl Reject {
    /// Counts this refusal.
    pub fn count(self, into: &mut Rejected) {
        match self {
            Reject::Stale => into.stale += 1,
            Reject::Duplicate => into.duplicate += 1,
            Reject::Mismatched => into.mismatched += 1,
            Reject::Future => into.future += 1,
        }
    }
}

/// A receiver's side: admits a decoded message or says why not, remembering the last sequence
/// number taken per sender and channel (Zenoh orders one key's messages, not several keys').
#[derive(Debug, Clone)]
pub struct Gate {
    mission: String,
    last: BTreeMap<(Sender, Channel), u64>,
}

impl Gate {
    pub fn new(mission: &str) -> Gate {
        Gate { mission: mission.to_string(), last: BTreeMap::new() }
    }

    /// `key_uav` is the UAV id the key ends in (None on world-sim's keys); `latest` is the
    /// latest simulated time the receiver accepts a message for.
    pub fn admit(
        &mut self,
        channel: Channel,
        key_uav: Option<u32>,
        envelope: &Envelope,
        latest: f64,
    ) -> Result<(), Reject> {
        let owner = channel.owner(key_uav).ok_or(Reject::Mismatched)?;
        let named = channel.carries(&envelope.body).ok_or(Reject::Mismatched)?;
        let body_ok = match (named, owner) {
            (Some(id), Sender::Uav(k)) => id == k,
            (None, Sender::World) => true,
            _ => false,
        };
        if envelope.mission != self.mission || envelope.sender != owner || !body_ok {
            return Err(Reject::Mismatched);
        }
        // NaN is no time at all: refused with the future.
        if envelope.t.is_nan() || envelope.t > latest {
            return Err(Reject::Future);
        }
        // A put on a cell key counts only once world-sim names it, and its sender moves across
        // keys whose order Zenoh does not keep: a replay there names nothing new.
        if channel == Channel::Plan {
            return Ok(());
        }
        match self.last.get(&(owner, channel)) {
            Some(&last) if envelope.seq < last => return Err(Reject::Stale),
            Some(&last) if envelope.seq == last => return Err(Reject::Duplicate),
            _ => {}
        }
        self.last.insert((owner, channel), envelope.seq);
        Ok(())
    }
}

/// Why a mission id cannot name keys.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("mission id {0:?}: use 1 to 64 of A-Z a-z 0-9 - _")]
pub struct BadMissionId(pub String);

/// The key expressions of one mission: `tauswarm/<mission>/<kind>/<uav>`, and the cell keys
/// `tauswarm/<mission>/plan/<x>/<y>/<z>/<uav>`.
///
/// Namespaced so several missions (and parallel tests) share a Zenoh network without crosstalk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    root: String,
}

impl Keys {
    pub fn new(mission: &str) -> Result<Keys, BadMissionId> {
        let ok = !mission.is_empty()
            && mission.len() <= 64
            && mission.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(BadMissionId(mission.to_string()));
        }
        Ok(Keys { root: format!("tauswarm/{mission}") })
    }

    pub fn root(&self) -> &str {
        &self.root
    }

    /// World-sim to one agent.
    pub fn sense(&self, id: u32) -> String {
        format!("{}/sense/{id}", self.root)
    }

    /// One agent's outcomes and readiness, to world-sim.
    pub fn done(&self, id: u32) -> String {
        format!("{}/done/{id}", self.root)
    }

    pub fn dones(&self) -> String {
        format!("{}/done/*", self.root)
    }

    pub fn control(&self) -> String {
        format!("{}/control", self.root)
    }

    /// Liveliness tokens: `alive/<uav>` for agents, `alive/world` for world-sim.
    pub fn alive(&self, id: u32) -> String {
        format!("{}/alive/{id}", self.root)
    }

    pub fn alive_world(&self) -> String {
        format!("{}/alive/world", self.root)
    }

    pub fn alives(&self) -> String {
        format!("{}/alive/*", self.root)
    }

    /// Where UAV `id` says what it says while in `cell`.
    pub fn plan(&self, cell: Cell, id: u32) -> String {
        format!("{}/plan/{}/{}/{}/{id}", self.root, cell.x, cell.y, cell.z)
    }

    /// Everything said in `column`'s cells, at any height.
    pub fn plans_in(&self, column: Column) -> String {
        format!("{}/plan/{}/{}/*/*", self.root, column.x, column.y)
    }

    /// The UAV id at the end of a key of this mission, e.g. `.../done/3` → 3.
    pub fn uav_of(&self, key: &str) -> Option<u32> {
        key.strip_prefix(&self.root)?.rsplit('/').next()?.parse().ok()
    }
}

/// A cube of space, the radio's range on a side (`plan/<x>/<y>/<z>/<uav>`): a UAV says what it
/// says on its cell's key and listens to the cells a sender within range can be in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
    pub z: i32,
}

impl Cell {
    /// The cell holding `p` (NED, m) for cells of `size` m; None where `p` is not finite or lies
    /// beyond the cells' numbering (2^31 cells out), or `size` is not a positive length.
    pub fn of(p: [f64; 3], size: f64) -> Option<Cell> {
        if !(size > 0.0 && size.is_finite()) {
            return None;
        }
        let index = |v: f64| {
            let c = (v / size).floor();
            (c.is_finite() && c >= f64::from(i32::MIN) && c <= f64::from(i32::MAX)).then_some(c as i32)
        };
        Some(Cell { x: index(p[0])?, y: index(p[1])?, z: index(p[2])? })
    }

    /// Every cell meeting the cube of half-side `reach` around `p`, in order; empty where `p` has
    /// no cell.
    pub fn around(p: [f64; 3], reach: f64, size: f64) -> Vec<Cell> {
        let (Some(lo), Some(hi)) = (Cell::of(p.map(|v| v - reach), size), Cell::of(p.map(|v| v + reach), size)) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    out.push(Cell { x, y, z });
                }
            }
        }
        out
    }

    /// Whether this cell meets the cube of half-side `reach` around `p`.
    pub fn meets(&self, p: [f64; 3], reach: f64, size: f64) -> bool {
        meets(self.x, p[0], reach, size) && meets(self.y, p[1], reach, size) && meets(self.z, p[2], reach, size)
    }
}

/// Whether cell index `c` of side `size` meets [v - reach, v + reach] on one axis.
fn meets(c: i32, v: f64, reach: f64, size: f64) -> bool {
    let lo = f64::from(c) * size;
    v + reach >= lo && v - reach < lo + size
}

/// The cells above one another at (x, y): what an agent subscribes to (`plan/<x>/<y>/*/*`).
///
/// UAVs fly within a few hundred metres of the ground, a few cells high at most: a column per
/// subscription declares a third as often as a cell would, and hears little more.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Column {
    pub x: i32,
    pub y: i32,
}

impl Column {
    /// Every column meeting the square of half-side `reach` around `p` (its x and y), in order;
    /// empty where `p` has no cell.
    pub fn around(p: [f64; 3], reach: f64, size: f64) -> Vec<Column> {
        let mut out: Vec<Column> =
            Cell::around([p[0], p[1], 0.0], reach, size).into_iter().map(|c| Column { x: c.x, y: c.y }).collect();
        out.dedup();
        out
    }

    /// Whether this column meets the square of half-side `reach` around `p`.
    pub fn meets(&self, p: [f64; 3], reach: f64, size: f64) -> bool {
        meets(self.x, p[0], reach, size) && meets(self.y, p[1], reach, size)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_holds_its_points_and_its_neighbourhood_is_the_cells_a_cube_meets() {
        assert_eq!(Cell::of([0.0, -0.1, 59.9], 30.0), Some(Cell { x: 0, y: -1, z: 1 }));
        assert_eq!(Cell::of([f64::NAN, 0.0, 0.0], 30.0), None);
        assert_eq!(Cell::of([1e300, 0.0, 0.0], 30.0), None);
        assert_eq!(Cell::of([0.0; 3], 0.0), None);
        let around = Cell::around([15.0, 15.0, 15.0], 30.0, 30.0);
        assert_eq!(around.len(), 27);
        assert!(around.iter().all(|c| c.meets([15.0, 15.0, 15.0], 30.0, 30.0)));
        assert!(!Cell { x: 2, y: 0, z: 0 }.meets([15.0, 15.0, 15.0], 30.0, 30.0));
        // Every point within the reach lies in a cell of the neighbourhood.
        for (i, d) in [[29.0, 0.0, 0.0], [-20.0, 20.0, -20.0], [0.0, -29.9, 5.0]].iter().enumerate() {
            let q = [15.0 + d[0], 15.0 + d[1], 15.0 + d[2]];
            assert!(around.contains(&Cell::of(q, 30.0).unwrap()), "point {i}");
        }
        let columns = Column::around([15.0, 15.0, 15.0], 30.0, 30.0);
        assert_eq!(columns.len(), 9);
        assert!(around.iter().all(|c| columns.contains(&Column { x: c.x, y: c.y })));
        assert!(columns.iter().all(|c| c.meets([15.0, 15.0, 1e4], 30.0, 30.0)));
        assert!(!Column { x: 0, y: 2 }.meets([15.0, 15.0, 15.0], 30.0, 30.0));
        let k = Keys::new("m").unwrap();
        let c = Cell { x: -1, y: 2, z: 0 };
        assert_eq!(k.plan(c, 7), "tauswarm/m/plan/-1/2/0/7");
        assert_eq!(k.plans_in(Column { x: -1, y: 2 }), "tauswarm/m/plan/-1/2/*/*");
        assert_eq!(k.uav_of(&k.plan(c, 7)), Some(7));
    }

    #[test]
    fn keys_are_namespaced_and_ids_parse() {
        let k = Keys::new("urban-42").unwrap();
        assert_eq!(k.done(3), "tauswarm/urban-42/done/3");
        assert_eq!(k.uav_of(&k.done(3)), Some(3));
        assert_eq!(k.uav_of("tauswarm/other/done/3"), None);
        assert_eq!(k.uav_of(&k.alive_world()), None);
        assert!(Keys::new("a/b").is_err() && Keys::new("").is_err() && Keys::new("x*").is_err());
    }
}
