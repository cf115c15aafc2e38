//! A PX4-like vehicle's side of the link, as world-sim's simulated vehicles speak it: heartbeats
//! with the PX4 autopilot type, OFFBOARD only after a setpoint stream, arming, setpoints followed,
//! the state streamed, and a hold when the offboard stream stops (`COM_OF_LOSS_T`).

use glam::DVec3;
use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_ACK_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag,
    MavResult, MavState, MavType,
};
use serde::{Deserialize, Serialize};

use crate::messages::{PX4_OFFBOARD, Setpoint, setpoint_of};

/// PX4's main mode POSCTL: what the vehicle is in before OFFBOARD, and falls back to.
const PX4_POSCTL: u8 = 3;
/// PX4's main mode AUTO, sub-mode LAND.
const PX4_AUTO: u8 = 4;
const PX4_AUTO_LAND: u8 = 6;

/// A PX4-like vehicle's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Px4Config {
    /// Its MAVLink system id (PX4 SITL: 1 + instance).
    pub system_id: u8,
    /// `COM_OF_LOSS_T`: the setpoint silence after which OFFBOARD is left for a hold, s.
    pub offboard_loss: f64,
    /// `LOCAL_POSITION_NED` per second.
    pub state_rate: f64,
    /// Its local origin in the mission frame.
    pub home: DVec3,
}

impl Px4Config {
    pub fn new(system_id: u8, home: DVec3) -> Px4Config {
        Px4Config { system_id, offboard_loss: 1.0, state_rate: 50.0, home }
    }
}

/// What the vehicle follows now, in the mission frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// Hold still here (not in OFFBOARD, or the stream was lost).
    Hold(DVec3),
    /// The latest offboard setpoint, received at `at` (the vehicle's clock).
    Follow { setpoint: Setpoint, at: f64 },
    /// Descend from here at `AUTO.LAND`'s speed until on the ground.
    Land { from: DVec3, at: f64 },
}

/// What the vehicle did, for world-sim's log and results.
#[derive(Debug, Clone, PartialEq)]
pub enum Px4Event {
    Offboard,
    Armed,
    /// OFFBOARD refused: the setpoint stream was not running.
    ModeRefused,
    /// The setpoint stream stopped for `offboard_loss`: holding.
    OffboardLost {
        silent_s: f64,
    },
    Landing,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Position,
    Offboard,
    Land,
}

/// One PX4-like vehicle's link state.
#[derive(Debug, Clone)]
pub struct Px4 {
    cfg: Px4Config,
    mode: Mode,
    armed: bool,
    /// Receipt times of the recent setpoints (the last second's), for the stream check.
    recent: Vec<f64>,
    setpoint: Option<(Setpoint, f64)>,
    hold: Option<DVec3>,
    landing: Option<(DVec3, f64)>,
    next_heartbeat: f64,
    next_state: f64,
    /// Setpoints received, and their receipt times' gaps (for the rate and jitter).
    received: u64,
    events: Vec<Px4Event>,
    boot: Option<f64>,
}

impl Px4 {
    pub fn new(cfg: Px4Config) -> Px4 {
        Px4 {
            cfg,
            mode: Mode::Position,
            armed: false,
            recent: Vec::new(),
            setpoint: None,
            hold: None,
            landing: None,
            next_heartbeat: f64::NEG_INFINITY,
            next_state: f64::NEG_INFINITY,
            received: 0,
            events: Vec::new(),
            boot: None,
        }
    }

    pub fn header(&self) -> MavHeader {
        MavHeader { system_id: u32::from(self.cfg.system_id), component_id: 1, sequence: 0 }
    }

    pub fn armed(&self) -> bool {
        self.armed
    }

    pub fn in_offboard(&self) -> bool {
        self.mode == Mode::Offboard
    }

    /// Offboard setpoints received so far.
    pub fn setpoints_received(&self) -> u64 {
        self.received
    }

    pub fn take_events(&mut self) -> Vec<Px4Event> {
        std::mem::take(&mut self.events)
    }

    /// One message from the companion; the acknowledgement it calls for, if any.
    pub fn receive(&mut self, now: f64, msg: &MavMessage) -> Option<MavMessage> {
        match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) if d.target_system == self.cfg.system_id => {
                let sp = setpoint_of(d, self.cfg.home)?;
                self.received += 1;
                self.recent.retain(|&t| now - t <= 1.0);
                self.recent.push(now);
                self.setpoint = Some((sp, now));
                None
            }
            MavMessage::COMMAND_LONG(c) if c.target_system == self.cfg.system_id => {
                let result = match c.command {
                    MavCmd::MAV_CMD_DO_SET_MODE if c.param2 as u8 == PX4_OFFBOARD => {
                        // PX4 wants the stream running (> 2 Hz) before it switches.
                        if self.streaming(now) {
                            if self.mode != Mode::Offboard {
                                self.mode = Mode::Offboard;
                                self.hold = None;
                                self.events.push(Px4Event::Offboard);
                            }
                            MavResult::MAV_RESULT_ACCEPTED
                        } else {
                            self.events.push(Px4Event::ModeRefused);
                            MavResult::MAV_RESULT_TEMPORARILY_REJECTED
                        }
                    }
                    MavCmd::MAV_CMD_DO_SET_MODE => MavResult::MAV_RESULT_UNSUPPORTED,
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                        let arm = c.param1 >= 0.5;
                        if arm && !self.armed {
                            self.events.push(Px4Event::Armed);
                        }
                        self.armed = arm;
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    MavCmd::MAV_CMD_NAV_LAND => {
                        if self.mode != Mode::Land {
                            self.mode = Mode::Land;
                            self.events.push(Px4Event::Landing);
                        }
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                };
                Some(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command: c.command, result }))
            }
            _ => None,
        }
    }

    fn streaming(&self, now: f64) -> bool {
        self.recent.iter().filter(|&&t| now - t <= 1.0).count() > 2
    }

    /// What to follow at `now`, the vehicle being at `here`. An OFFBOARD vehicle whose stream
    /// stopped for `offboard_loss` holds where it is and leaves OFFBOARD (PX4's Hold failover).
    pub fn target(&mut self, now: f64, here: DVec3) -> Target {
        if self.mode == Mode::Offboard
            && let Some((_, at)) = self.setpoint
            && now - at > self.cfg.offboard_loss
        {
            self.mode = Mode::Position;
            self.hold = Some(here);
            self.events.push(Px4Event::OffboardLost { silent_s: now - at });
        }
        match (self.mode, self.setpoint) {
            (Mode::Offboard, Some((setpoint, at))) if self.armed => Target::Follow { setpoint, at },
            (Mode::Land, _) => {
                let (from, at) = *self.landing.get_or_insert((here, now));
                Target::Land { from, at }
            }
            _ => Target::Hold(*self.hold.get_or_insert(here)),
        }
    }

    /// The messages due at `now` for a vehicle at `p` with velocity `v` (mission frame).
    pub fn poll(&mut self, now: f64, p: DVec3, v: DVec3) -> Vec<MavMessage> {
        let boot = *self.boot.get_or_insert(now);
        let mut out = Vec::new();
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + 1.0;
            let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
            if self.armed {
                base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
            }
            let custom_mode = match self.mode {
                Mode::Position => u32::from(PX4_POSCTL) << 16,
                Mode::Offboard => u32::from(PX4_OFFBOARD) << 16,
                Mode::Land => (u32::from(PX4_AUTO_LAND) << 24) | (u32::from(PX4_AUTO) << 16),
            };
            out.push(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                base_mode,
                system_status: if self.armed { MavState::MAV_STATE_ACTIVE } else { MavState::MAV_STATE_STANDBY },
                mavlink_version: 3,
            }));
        }
        if now >= self.next_state {
            self.next_state = if self.next_state.is_finite() && now - self.next_state < 1.0 {
                self.next_state + 1.0 / self.cfg.state_rate
            } else {
                now + 1.0 / self.cfg.state_rate
            };
            let local = p - self.cfg.home;
            let f = |x: f64| x as f32;
            out.push(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ((now - boot) * 1e3).clamp(0.0, f64::from(u32::MAX)) as u32,
                x: f(local.x),
                y: f(local.y),
                z: f(local.z),
                vx: f(v.x),
                vy: f(v.y),
                vz: f(v.z),
            }));
        }
        out
    }
}
