//! The few MAVLink messages both sides build and read, in the mission frame on this side.

use glam::DVec3;
use mavlink::dialects::common::{MavFrame, MavMessage, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA};
use serde::{Deserialize, Serialize};

/// PX4's main mode number for OFFBOARD (`custom_mode` carries it in bits 16 to 23).
pub const PX4_OFFBOARD: u8 = 6;

/// MAV_COMP_ID_ONBOARD_COMPUTER: the component an agent speaks as.
pub const COMPANION_COMPONENT: u8 = 191;

/// Position, velocity and acceleration set; yaw and yaw rate ignored (`0b1100_0000_0000`).
pub const FEED_FORWARD_MASK: u16 = 3072;

/// PX4's main mode in a heartbeat's `custom_mode`.
pub fn custom_mode_main(custom_mode: u32) -> u8 {
    ((custom_mode >> 16) & 0xff) as u8
}

/// Where the vehicle should be now, and with what velocity and acceleration, in the mission frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Setpoint {
    pub p: DVec3,
    pub v: DVec3,
    pub a: DVec3,
}

impl Setpoint {
    /// Holding still at `p`.
    pub fn hold(p: DVec3) -> Setpoint {
        Setpoint { p, v: DVec3::ZERO, a: DVec3::ZERO }
    }

    /// The message for an autopilot whose local frame starts at `home` in the mission frame.
    pub fn message(&self, home: DVec3, target_system: u8, target_component: u8, time_boot_ms: u32) -> MavMessage {
        let p = self.p - home;
        let f = |x: f64| x as f32;
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms,
            x: f(p.x),
            y: f(p.y),
            z: f(p.z),
            vx: f(self.v.x),
            vy: f(self.v.y),
            vz: f(self.v.z),
            afx: f(self.a.x),
            afy: f(self.a.y),
            afz: f(self.a.z),
            yaw: 0.0,
            yaw_rate: 0.0,
            type_mask: PositionTargetTypemask::from_bits_truncate(FEED_FORWARD_MASK),
            target_system,
            target_component,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        })
    }
}

/// What a `SET_POSITION_TARGET_LOCAL_NED` asks, in the mission frame, if this side can follow it:
/// the local NED frame and position set (velocity and acceleration, when set, as feed-forward).
pub fn setpoint_of(d: &SET_POSITION_TARGET_LOCAL_NED_DATA, home: DVec3) -> Option<Setpoint> {
    let mask = d.type_mask.bits();
    if d.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED || mask & 0b111 != 0 {
        return None;
    }
    let v3 = |x: f32, y: f32, z: f32| DVec3::new(f64::from(x), f64::from(y), f64::from(z));
    let p = v3(d.x, d.y, d.z) + home;
    let v = if mask & 0b111_000 == 0 { v3(d.vx, d.vy, d.vz) } else { DVec3::ZERO };
    let a = if mask & 0b111_000_000 == 0 { v3(d.afx, d.afy, d.afz) } else { DVec3::ZERO };
    let sp = Setpoint { p, v, a };
    [sp.p, sp.v, sp.a].iter().all(|x| x.is_finite()).then_some(sp)
}

/// The vehicle's state as its autopilot reported it, in the mission frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// When it was received, on the receiver's clock, s.
    pub at: f64,
    pub p: DVec3,
    pub v: DVec3,
}
