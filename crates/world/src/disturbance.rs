//! Wind, sensor noise and model error, seeded. Every random number is a pure function of the
//! seed, the UAV, the physics step and what it is for, so both runners draw the same ones in any
//! order, and a calm config draws none.

use glam::DVec3;
use scenario::Disturbance;
use vehicle::QuadParams;

/// What a random number is for: separate streams that never share a draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Channel {
    Gust = 1,
    Position = 2,
    Velocity = 3,
    Obstacle = 4,
    BodyPosition = 5,
    BodyVelocity = 6,
    /// The radio: `uav` is the sender, `index` twice the receiver (plus one for the jitter).
    Radio = 7,
    /// A sender's latest plan handed to a UAV coming into range: as `Radio`.
    Handover = 8,
    /// The sensor missing a building's nearest point, a ray's return, a body (`sensor.miss`).
    MissNearest = 9,
    MissRay = 10,
    MissBody = 11,
}

/// Which draw: the seed, the UAV (index), the physics step, the channel and an index within it
/// (an obstacle point, a body).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    pub seed: u64,
    pub uav: usize,
    pub step: u64,
    pub channel: Channel,
    pub index: usize,
}

impl Draw {
    fn hash(&self) -> u64 {
        let mut h = mix(self.seed ^ 0x7461_7573_7761_726d);
        for x in [self.uav as u64, self.step, self.channel as u64, self.index as u64] {
            h = mix(h ^ x);
        }
        h
    }

    /// One uniform number in [0, 1).
    pub fn uniform(&self) -> f64 {
        (mix(self.hash().wrapping_add(0x9E37_79B9_7F4A_7C15)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Three independent standard normal numbers.
    pub fn normal3(&self) -> DVec3 {
        let mut h = self.hash();
        let mut next = || {
            h = mix(h.wrapping_add(0x9E37_79B9_7F4A_7C15));
            // In (0, 1]: the logarithm below stays finite.
            ((h >> 11) as f64 + 1.0) / (1u64 << 53) as f64
        };
        let (u1, u2, u3, u4) = (next(), next(), next(), next());
        let r1 = (-2.0 * u1.ln()).sqrt();
        let r2 = (-2.0 * u3.ln()).sqrt();
        let tau = std::f64::consts::TAU;
        DVec3::new(r1 * (tau * u2).cos(), r1 * (tau * u2).sin(), r2 * (tau * u4).cos())
    }
}

/// SplitMix64's finaliser: a good 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The wind each UAV flies in: the mean plus its own gusts, an Ornstein-Uhlenbeck process per
/// axis (exact discretisation, so the step size does not change its statistics).
#[derive(Debug, Clone)]
pub struct Weather {
    mean: DVec3,
    std: f64,
    time: f64,
    seed: u64,
    gusts: Vec<DVec3>,
}

impl Weather {
    pub fn new(d: &Disturbance, seed: u64, uavs: usize) -> Weather {
        let mut w = Weather {
            mean: DVec3::from_array(d.wind_mean),
            std: d.gust_std,
            time: d.gust_time,
            seed,
            gusts: vec![DVec3::ZERO; uavs],
        };
        // The gusts start in their stationary distribution, not at zero.
        if w.std > 0.0 {
            for (i, g) in w.gusts.iter_mut().enumerate() {
                *g = Draw { seed, uav: i, step: u64::MAX, channel: Channel::Gust, index: 0 }.normal3() * w.std;
            }
        }
        w
    }

    /// The wind at UAV `i` now, NED, m/s.
    pub fn wind(&self, i: usize) -> DVec3 {
        self.mean + self.gusts[i]
    }

    /// The gusts after physics step `step` of length `dt`.
    pub fn advance(&mut self, step: u64, dt: f64) {
        let gust = self.stepper(dt);
        for (i, g) in self.gusts.iter_mut().enumerate() {
            gust.advance(i, step, g);
        }
    }

    /// How each UAV's gust evolves over steps of length `dt`, and every gust, to advance apart:
    /// each depends only on its own past and draws.
    pub fn split(&mut self, dt: f64) -> (GustStep, &mut [DVec3]) {
        (self.stepper(dt), &mut self.gusts)
    }

    fn stepper(&self, dt: f64) -> GustStep {
        let keep = (-dt / self.time).exp();
        GustStep {
            mean: self.mean,
            on: self.std > 0.0,
            keep,
            spread: self.std * (1.0 - keep * keep).sqrt(),
            seed: self.seed,
        }
    }
}

/// One physics step of a UAV's gust (a first-order Gauss-Markov process).
#[derive(Debug, Clone, Copy)]
pub struct GustStep {
    pub mean: DVec3,
    on: bool,
    keep: f64,
    spread: f64,
    seed: u64,
}

impl GustStep {
    /// UAV `uav`'s gust `g` after physics step `step`.
    pub fn advance(&self, uav: usize, step: u64, g: &mut DVec3) {
        if self.on {
            let n = Draw { seed: self.seed, uav, step, channel: Channel::Gust, index: 0 }.normal3();
            *g = *g * self.keep + n * self.spread;
        }
    }
}

/// What the flight controller believes the vehicle is: its mass and inertia off by the errors.
pub fn believed(params: &QuadParams, d: &Disturbance) -> QuadParams {
    QuadParams {
        mass: params.mass * (1.0 + d.mass_error),
        inertia: params.inertia.map(|j| j * (1.0 + d.inertia_error)),
        ..*params
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_standard_normal_independent_and_repeatable() {
        let d = |step, index| Draw { seed: 3, uav: 1, step, channel: Channel::Position, index }.normal3();
        assert_eq!(d(5, 0), d(5, 0));
        assert_ne!(d(5, 0), d(6, 0));
        assert_ne!(d(5, 0), d(5, 1));
        let n = 20_000;
        let xs: Vec<f64> = (0..n).flat_map(|k| d(k, 0).to_array()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.02 && (var - 1.0).abs() < 0.03, "mean {mean}, variance {var}");
    }

    #[test]
    fn gusts_keep_their_spread_and_a_calm_sky_is_still() {
        let d = Disturbance { wind_mean: [1.0, 0.0, 0.0], gust_std: 2.0, gust_time: 1.0, ..Disturbance::default() };
        let mut w = Weather::new(&d, 7, 2);
        let mut sq = 0.0;
        let steps = 200_000;
        for k in 0..steps {
            w.advance(k, 1e-3);
            sq += (w.wind(0) - DVec3::X).length_squared();
        }
        let per_axis = (sq / steps as f64 / 3.0).sqrt();
        assert!((per_axis - 2.0).abs() < 0.4, "gust std {per_axis}");
        let calm = Weather::new(&Disturbance::default(), 7, 2);
        assert_eq!(calm.wind(1), DVec3::ZERO);
    }
}
