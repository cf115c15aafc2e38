//! The companion computer's side: find the autopilot, stream setpoints, switch to OFFBOARD, arm,
//! fly what the planner wants, and hold (or land) when something it relies on fails.

use glam::DVec3;
use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState, MavType,
};
use serde::{Deserialize, Serialize};

use crate::SettingError;
use crate::messages::{COMPANION_COMPONENT, Measured, PX4_OFFBOARD, Setpoint, custom_mode_main};

/// What the vehicle does when the agent cannot go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Failsafe {
    /// Hold the position it had (a zero-velocity setpoint, streamed on).
    Hold,
    /// `MAV_CMD_NAV_LAND`: the autopilot lands where it is.
    Land,
}

/// Why the failsafe was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Why {
    /// The autopilot's heartbeats stopped.
    AutopilotLost,
    /// The swarm's network is gone (the router, or every neighbour's token).
    SwarmLost,
    /// The planner gave nothing flyable.
    PlannerError,
    /// The autopilot refused or never answered OFFBOARD or arming.
    Refused,
}

impl std::fmt::Display for Why {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Why::AutopilotLost => "the autopilot's heartbeats stopped",
            Why::SwarmLost => "the swarm's network is gone",
            Why::PlannerError => "the planner gave nothing flyable",
            Why::Refused => "the autopilot would not take OFFBOARD or arm",
        })
    }
}

/// Where the link stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// No heartbeat from an autopilot yet.
    Connecting,
    /// Streaming setpoints before asking for OFFBOARD (PX4 refuses the switch without them).
    Streaming,
    /// `MAV_CMD_DO_SET_MODE` (OFFBOARD) sent, not yet acknowledged.
    Switching,
    /// `MAV_CMD_COMPONENT_ARM_DISARM` sent, not yet acknowledged.
    Arming,
    /// In OFFBOARD and armed: the planner's setpoints fly.
    Flying,
    /// Holding or landing, and staying so.
    Failsafe(Failsafe, Why),
}

/// What happened on the link, for the log.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    AutopilotFound { system: u8, component: u8 },
    Accepted { command: &'static str },
    Refused { command: &'static str, result: MavResult, tries: u32 },
    Unanswered { command: &'static str, tries: u32 },
    AutopilotLost { silent_s: f64 },
    AutopilotBack,
    Failsafe { action: Failsafe, why: Why },
}

/// The companion side's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// The system id the agent speaks as (its own, beside the autopilot's).
    pub system_id: u8,
    /// Setpoints per second (PX4 needs more than 2; 20 to 50 is usual).
    pub setpoint_rate: f64,
    /// How long the stream runs before OFFBOARD is asked for, s.
    pub stream_first: f64,
    /// Between two tries of an unanswered or refused command, s.
    pub retry: f64,
    /// Tries of each command before the failsafe.
    pub tries: u32,
    /// The autopilot's silence that counts as a lost link, s.
    pub heartbeat_timeout: f64,
    pub failsafe: Failsafe,
    /// The vehicle's local origin in the mission frame: mission = local + home.
    pub home: DVec3,
}

impl Config {
    /// PX4's usual values for a vehicle whose local origin is `home`.
    pub fn px4(home: DVec3) -> Config {
        Config {
            system_id: 245,
            setpoint_rate: 50.0,
            stream_first: 1.0,
            retry: 0.5,
            tries: 10,
            heartbeat_timeout: 3.0,
            failsafe: Failsafe::Hold,
            home,
        }
    }

    pub fn check(&self) -> Result<(), SettingError> {
        if !(self.setpoint_rate >= 20.0 && self.setpoint_rate <= 1000.0) {
            return Err(SettingError::SetpointRate(self.setpoint_rate));
        }
        for (name, value) in [
            ("stream_first", self.stream_first),
            ("retry", self.retry),
            ("--heartbeat-timeout", self.heartbeat_timeout),
        ] {
            if !(value > 0.0 && value < 1e6) {
                return Err(SettingError::Seconds { name, value });
            }
        }
        if !self.home.is_finite() {
            return Err(SettingError::Home(self.home.to_array()));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    command: MavCmd,
    sent_at: f64,
    tries: u32,
}

/// The companion side of one vehicle's link.
#[derive(Debug, Clone)]
pub struct Offboard {
    cfg: Config,
    phase: Phase,
    /// The autopilot's system and component, once heard.
    autopilot: Option<(u8, u8)>,
    last_heartbeat_in: f64,
    lost: bool,
    /// The autopilot's own word on its state (from its heartbeats).
    armed: bool,
    offboard: bool,
    next_heartbeat: f64,
    next_setpoint: f64,
    streaming_since: f64,
    pending: Option<Pending>,
    state: Option<Measured>,
    held: Option<DVec3>,
    /// Setpoints sent so far.
    sent: u64,
    events: Vec<Event>,
    /// The first poll's time: `time_boot_ms` counts from it.
    boot: Option<f64>,
    flown: bool,
}

fn name(command: MavCmd) -> &'static str {
    match command {
        MavCmd::MAV_CMD_DO_SET_MODE => "OFFBOARD (MAV_CMD_DO_SET_MODE)",
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => "arm (MAV_CMD_COMPONENT_ARM_DISARM)",
        MavCmd::MAV_CMD_NAV_LAND => "land (MAV_CMD_NAV_LAND)",
        _ => "a command",
    }
}

impl Offboard {
    pub fn new(cfg: Config) -> Offboard {
        Offboard {
            cfg,
            phase: Phase::Connecting,
            autopilot: None,
            last_heartbeat_in: f64::NEG_INFINITY,
            lost: false,
            armed: false,
            offboard: false,
            next_heartbeat: f64::NEG_INFINITY,
            next_setpoint: f64::NEG_INFINITY,
            streaming_since: 0.0,
            pending: None,
            state: None,
            held: None,
            sent: 0,
            events: Vec::new(),
            boot: None,
            flown: false,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// In OFFBOARD and armed, with a live autopilot: the planner's setpoints are what flies.
    pub fn flying(&self) -> bool {
        self.phase == Phase::Flying && !self.lost
    }

    /// Whether the vehicle was ever in OFFBOARD and armed under this link.
    pub fn has_flown(&self) -> bool {
        self.flown
    }

    /// The vehicle's latest state, in the mission frame.
    pub fn state(&self) -> Option<Measured> {
        self.state
    }

    /// The header the agent's messages go out with (the link numbers them).
    pub fn header(&self) -> MavHeader {
        MavHeader { system_id: u32::from(self.cfg.system_id), component_id: COMPANION_COMPONENT, sequence: 0 }
    }

    /// Setpoints sent so far.
    pub fn setpoints_sent(&self) -> u64 {
        self.sent
    }

    /// What happened since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// One message from the link.
    pub fn receive(&mut self, now: f64, header: MavHeader, msg: &MavMessage) {
        // MAVLink 2 system ids above 255 cannot be a PX4 autopilot's.
        let Ok(sender) = u8::try_from(header.system_id) else { return };
        if let Some((system, _)) = self.autopilot
            && sender != system
        {
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(hb) if is_autopilot(hb) => {
                if self.autopilot.is_none() {
                    self.autopilot = Some((sender, header.component_id));
                    self.events.push(Event::AutopilotFound { system: sender, component: header.component_id });
                }
                if self.lost {
                    self.lost = false;
                    self.events.push(Event::AutopilotBack);
                }
                self.last_heartbeat_in = now;
                self.armed = hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                self.offboard = hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
                    && custom_mode_main(hb.custom_mode) == PX4_OFFBOARD;
            }
            MavMessage::COMMAND_ACK(ack) => {
                let Some(p) = self.pending else { return };
                if ack.command != p.command || ack.result == MavResult::MAV_RESULT_IN_PROGRESS {
                    return;
                }
                if ack.result == MavResult::MAV_RESULT_ACCEPTED {
                    self.pending = None;
                    self.events.push(Event::Accepted { command: name(p.command) });
                    self.phase = match (self.phase, p.command) {
                        (Phase::Switching, MavCmd::MAV_CMD_DO_SET_MODE) => Phase::Arming,
                        (Phase::Arming, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM) => {
                            self.flown = true;
                            Phase::Flying
                        }
                        (phase, _) => phase,
                    };
                } else {
                    self.events.push(Event::Refused { command: name(p.command), result: ack.result, tries: p.tries });
                    // Tried again at the next retry, as an unanswered one.
                }
            }
            MavMessage::LOCAL_POSITION_NED(d) => {
                let v3 = |x: f32, y: f32, z: f32| DVec3::new(f64::from(x), f64::from(y), f64::from(z));
                let p = v3(d.x, d.y, d.z) + self.cfg.home;
                let v = v3(d.vx, d.vy, d.vz);
                if p.is_finite() && v.is_finite() {
                    self.state = Some(Measured { at: now, p, v });
                }
            }
            _ => {}
        }
    }

    /// Hold (or land) from now on, for `why`; a second call changes nothing.
    pub fn failsafe(&mut self, why: Why) {
        if matches!(self.phase, Phase::Failsafe(..)) {
            return;
        }
        let action = self.cfg.failsafe;
        self.phase = Phase::Failsafe(action, why);
        self.held = self.state.map(|s| s.p);
        self.events.push(Event::Failsafe { action, why });
        self.pending = match action {
            Failsafe::Land => Some(Pending { command: MavCmd::MAV_CMD_NAV_LAND, sent_at: f64::NEG_INFINITY, tries: 0 }),
            Failsafe::Hold => None,
        };
    }

    /// The messages due at `now`. `wanted` is what the planner wants flown (None: hold where the
    /// vehicle is, or at `standby` while it has not flown).
    pub fn poll(&mut self, now: f64, wanted: Option<Setpoint>, standby: DVec3) -> Vec<MavMessage> {
        let boot = *self.boot.get_or_insert(now);
        let mut out = Vec::new();
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + 1.0;
            out.push(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }));
        }
        let Some((system, component)) = self.autopilot else { return out };
        let silent = now - self.last_heartbeat_in;
        if !self.lost && silent > self.cfg.heartbeat_timeout {
            self.lost = true;
            self.events.push(Event::AutopilotLost { silent_s: silent });
            self.failsafe(Why::AutopilotLost);
        }
        if self.phase == Phase::Connecting {
            self.phase = Phase::Streaming;
            self.streaming_since = now;
        }
        let landing = matches!(self.phase, Phase::Failsafe(Failsafe::Land, _));
        if !landing && now >= self.next_setpoint {
            // On schedule, not from now: the rate holds whatever the poll's jitter.
            self.next_setpoint = if self.next_setpoint.is_finite() && now - self.next_setpoint < 1.0 {
                self.next_setpoint + 1.0 / self.cfg.setpoint_rate
            } else {
                now + 1.0 / self.cfg.setpoint_rate
            };
            let sp = match self.phase {
                Phase::Flying => wanted.unwrap_or_else(|| Setpoint::hold(self.here(standby))),
                Phase::Failsafe(..) => Setpoint::hold(*self.held.get_or_insert(self.state.map_or(standby, |s| s.p))),
                _ => Setpoint::hold(standby),
            };
            let ms = ((now - boot) * 1e3).clamp(0.0, f64::from(u32::MAX)) as u32;
            out.push(sp.message(self.cfg.home, system, component, ms));
            self.sent += 1;
        }
        self.advance(now);
        if let Some(p) = &mut self.pending
            && now - p.sent_at >= self.cfg.retry
        {
            if p.tries >= self.cfg.tries {
                let (command, tries) = (p.command, p.tries);
                self.pending = None;
                self.events.push(Event::Unanswered { command: name(command), tries });
                if !matches!(self.phase, Phase::Failsafe(..)) {
                    self.failsafe(Why::Refused);
                }
            } else {
                p.sent_at = now;
                p.tries += 1;
                out.push(command(p.command, system, component));
            }
        }
        out
    }

    /// The next step of the start-up, once the one before is done.
    fn advance(&mut self, now: f64) {
        match self.phase {
            Phase::Streaming if now - self.streaming_since >= self.cfg.stream_first => {
                self.phase = Phase::Switching;
                if self.offboard {
                    self.phase = Phase::Arming;
                } else {
                    self.pending =
                        Some(Pending { command: MavCmd::MAV_CMD_DO_SET_MODE, sent_at: f64::NEG_INFINITY, tries: 0 });
                }
            }
            Phase::Arming if self.pending.is_none() => {
                if self.armed {
                    self.flown = true;
                    self.phase = Phase::Flying;
                } else {
                    self.pending = Some(Pending {
                        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                        sent_at: f64::NEG_INFINITY,
                        tries: 0,
                    });
                }
            }
            _ => {}
        }
    }

    fn here(&self, standby: DVec3) -> DVec3 {
        self.state.map_or(standby, |s| s.p)
    }
}

fn is_autopilot(hb: &HEARTBEAT_DATA) -> bool {
    hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
        && !matches!(hb.mavtype, MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER)
}

fn command(command: MavCmd, target_system: u8, target_component: u8) -> MavMessage {
    let (param1, param2) = match command {
        // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4 main mode OFFBOARD.
        MavCmd::MAV_CMD_DO_SET_MODE => (1.0, f32::from(PX4_OFFBOARD)),
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => (1.0, 0.0),
        _ => (0.0, 0.0),
    };
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1,
        param2,
        command,
        target_system,
        target_component,
        ..COMMAND_LONG_DATA::default()
    })
}
