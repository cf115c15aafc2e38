//! Paths of the virtual leader and of moving targets: straight legs with speed ramps, arcs, holds.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// One piece of a path as written in a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentSpec {
    /// Straight ahead for `duration` s, the speed changing evenly to `speed` (default: unchanged).
    Straight { duration: f64, speed: Option<f64> },
    /// A circular arc at constant speed, turning `turn_deg` degrees clockwise (seen from above) or counter-clockwise.
    Arc { radius: f64, turn_deg: f64, direction: Turn },
    /// Stand still for `duration` s (the speed must already be zero).
    Hold { duration: f64 },
}

/// Turning direction seen from above (NED: clockwise increases the heading).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turn {
    Cw,
    Ccw,
}

/// A path as written: where it starts, how it moves, then its pieces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// Absolute time at which the path is at `position`, s.
    pub start_time: f64,
    pub position: [f64; 3],
    /// Heading, degrees from north towards east.
    #[serde(default)]
    pub heading_deg: f64,
    /// Speed at `start_time`, m/s.
    #[serde(default)]
    pub speed: f64,
    #[serde(default, rename = "segment")]
    pub segments: Vec<SegmentSpec>,
}

/// Position, velocity, acceleration and heading of a moving point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathState {
    pub p: DVec3,
    pub v: DVec3,
    pub a: DVec3,
    /// Heading, rad, and its rate, rad/s.
    pub heading: f64,
    pub heading_rate: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    /// Speed v0 + accel·τ along the heading.
    Straight { accel: f64 },
    /// Constant speed around `center`, heading rate `rate` (positive clockwise).
    Arc { center: DVec3, radius: f64, rate: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t0: f64,
    t1: f64,
    p0: DVec3,
    heading0: f64,
    speed0: f64,
    motion: Motion,
}

/// An arc of a path: its centre and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathArc {
    pub center: DVec3,
    pub radius: f64,
}

/// How a leg of a path moves, as reports name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LegKind {
    Straight,
    Arc,
    /// A straight piece that starts and ends at rest.
    Hold,
}

impl LegKind {
    pub fn as_str(self) -> &'static str {
        match self {
            LegKind::Straight => "straight",
            LegKind::Arc => "arc",
            LegKind::Hold => "hold",
        }
    }
}

impl std::fmt::Display for LegKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// One piece of a compiled path, as reports name it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub t0: f64,
    pub t1: f64,
    pub kind: LegKind,
}

/// Why a path cannot be built; `segment` is the index in `segment`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    #[error("{field} = {value}: {why}")]
    Field { segment: Option<usize>, field: &'static str, value: f64, why: &'static str },
}

/// A compiled path: evaluate it at any absolute time.
///
/// Before `start_time` the start state is extrapolated at constant velocity;
/// after the last piece the final state continues at constant velocity
/// (at rest if the path ends stopped).
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    start: PathState,
    start_time: f64,
    pieces: Vec<Piece>,
    end: PathState,
    end_time: f64,
}

fn forward(h: f64) -> DVec3 {
    DVec3::new(h.cos(), h.sin(), 0.0)
}

fn right(h: f64) -> DVec3 {
    DVec3::new(-h.sin(), h.cos(), 0.0)
}

impl Path {
    pub fn new(spec: &PathSpec) -> Result<Self, PathError> {
        let bad = |segment, field, value, why| Err(PathError::Field { segment, field, value, why });
        if !spec.start_time.is_finite() {
            return bad(None, "start_time", spec.start_time, "must be finite");
        }
        if !(spec.speed >= 0.0 && spec.speed.is_finite()) {
            return bad(None, "speed", spec.speed, "must be zero or positive");
        }
        let mut t = spec.start_time;
        let mut p = DVec3::from_array(spec.position);
        let mut heading = spec.heading_deg.to_radians();
        let mut speed = spec.speed;
        let mut pieces = Vec::new();
        for (i, seg) in spec.segments.iter().enumerate() {
            let s = Some(i);
            let (duration, motion, end_speed) = match *seg {
                SegmentSpec::Straight { duration, speed: to } => {
                    if !(duration > 0.0 && duration.is_finite()) {
                        return bad(s, "duration", duration, "must be positive");
                    }
                    let to = to.unwrap_or(speed);
                    if !(to >= 0.0 && to.is_finite()) {
                        return bad(s, "speed", to, "must be zero or positive");
                    }
                    (duration, Motion::Straight { accel: (to - speed) / duration }, to)
                }
                SegmentSpec::Arc { radius, turn_deg, direction } => {
                    if !(radius > 0.0 && radius.is_finite()) {
                        return bad(s, "radius", radius, "must be positive");
                    }
                    if !(turn_deg > 0.0 && turn_deg.is_finite()) {
                        return bad(
                            s,
                            "turn_deg",
                            turn_deg,
                            "must be positive (choose the direction with `direction`)",
                        );
                    }
                    if speed <= 0.0 {
                        return bad(s, "speed", speed, "an arc needs the path to be moving when it starts");
                    }
                    let sign = if direction == Turn::Cw { 1.0 } else { -1.0 };
                    let center = p + sign * radius * right(heading);
                    let duration = radius * turn_deg.to_radians() / speed;
                    (duration, Motion::Arc { center, radius, rate: sign * speed / radius }, speed)
                }
                SegmentSpec::Hold { duration } => {
                    if !(duration > 0.0 && duration.is_finite()) {
                        return bad(s, "duration", duration, "must be positive");
                    }
                    if speed != 0.0 {
                        return bad(
                            s,
                            "speed",
                            speed,
                            "a hold needs the path to have stopped (end the previous leg at speed 0)",
                        );
                    }
                    (duration, Motion::Straight { accel: 0.0 }, 0.0)
                }
            };
            let piece = Piece { t0: t, t1: t + duration, p0: p, heading0: heading, speed0: speed, motion };
            let end = piece.state(piece.t1);
            pieces.push(piece);
            t += duration;
            p = end.p;
            heading = end.heading;
            speed = end_speed;
        }
        let h0 = spec.heading_deg.to_radians();
        let start = PathState {
            p: DVec3::from_array(spec.position),
            v: spec.speed * forward(h0),
            a: DVec3::ZERO,
            heading: h0,
            heading_rate: 0.0,
        };
        let end = PathState { p, v: speed * forward(heading), a: DVec3::ZERO, heading, heading_rate: 0.0 };
        Ok(Path { start, start_time: spec.start_time, pieces, end, end_time: t })
    }

    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    /// When the last piece ends.
    pub fn end_time(&self) -> f64 {
        self.end_time
    }

    /// The state at the end of the last piece.
    pub fn end_state(&self) -> PathState {
        self.end
    }

    /// The state at absolute time `t`.
    pub fn state(&self, t: f64) -> PathState {
        if t <= self.start_time {
            return PathState { p: self.start.p + self.start.v * (t - self.start_time), ..self.start };
        }
        if t >= self.end_time {
            return PathState { p: self.end.p + self.end.v * (t - self.end_time), ..self.end };
        }
        // Few pieces: a linear scan is as fast as a search.
        let piece = self.pieces.iter().find(|pc| t < pc.t1).unwrap_or(&self.pieces[self.pieces.len() - 1]);
        piece.state(t)
    }

    /// The pieces as legs (start, end, kind), in order.
    pub fn legs(&self) -> Vec<Leg> {
        self.pieces
            .iter()
            .map(|p| Leg {
                t0: p.t0,
                t1: p.t1,
                kind: match p.motion {
                    Motion::Arc { .. } => LegKind::Arc,
                    Motion::Straight { .. } if p.speed0 == 0.0 && self.speed_at_end(p) == 0.0 => LegKind::Hold,
                    Motion::Straight { .. } => LegKind::Straight,
                },
            })
            .collect()
    }

    /// Which leg `t` falls in (None before the start and after the end).
    pub fn leg_at(&self, t: f64) -> Option<usize> {
        if t < self.start_time || t > self.end_time {
            return None;
        }
        Some(self.pieces.iter().position(|pc| t < pc.t1).unwrap_or(self.pieces.len().saturating_sub(1)))
    }

    fn speed_at_end(&self, p: &Piece) -> f64 {
        p.state(p.t1).v.length()
    }

    /// The arcs, for summaries.
    pub fn arcs(&self) -> Vec<PathArc> {
        self.pieces
            .iter()
            .filter_map(|p| match p.motion {
                Motion::Arc { center, radius, .. } => Some(PathArc { center, radius }),
                Motion::Straight { .. } => None,
            })
            .collect()
    }
}

impl Piece {
    fn state(&self, t: f64) -> PathState {
        let tau = t - self.t0;
        match self.motion {
            Motion::Straight { accel } => {
                let f = forward(self.heading0);
                let speed = self.speed0 + accel * tau;
                PathState {
                    p: self.p0 + f * (self.speed0 * tau + 0.5 * accel * tau * tau),
                    v: f * speed,
                    a: f * accel,
                    heading: self.heading0,
                    heading_rate: 0.0,
                }
            }
            Motion::Arc { center, radius, rate } => {
                let heading = self.heading0 + rate * tau;
                let sign = rate.signum();
                let speed = self.speed0;
                PathState {
                    p: center - sign * radius * right(heading),
                    v: speed * forward(heading),
                    // Centripetal: towards the centre.
                    a: speed * rate * right(heading),
                    heading,
                    heading_rate: rate,
                }
            }
        }
    }
}

/// Heading-frame rotation of an offset (forward, right, down) and its rate of change.
pub fn rotate_offset(offset: DVec3, heading: f64) -> DVec3 {
    forward(heading) * offset.x + right(heading) * offset.y + DVec3::new(0.0, 0.0, offset.z)
}

/// d/dψ of [`rotate_offset`]: forward' = right, right' = -forward.
pub fn rotate_offset_rate(offset: DVec3, heading: f64) -> DVec3 {
    right(heading) * offset.x - forward(heading) * offset.y
}
