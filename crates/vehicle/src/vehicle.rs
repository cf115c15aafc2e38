//! A vehicle as the world flies it: the model, its onboard controller, its state, and one step.

use glam::DVec3;
use serde::Serialize;

use crate::controller::{Controller, Gains, Reference};
use crate::model::{QuadModel, QuadState};
use crate::params::QuadParams;

/// One quadrotor with its flight controller. The controller runs every step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    model: QuadModel,
    /// What the controller believes the vehicle is (the true model unless a model error is set).
    believed: QuadModel,
    controller: Controller,
    state: QuadState,
    last: StepInfo,
}

/// What the rotors did on the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StepInfo {
    /// Rotor speed magnitudes, rad/s.
    pub rotors: [f64; 4],
    /// Whether the mixer had to clip a rotor.
    pub saturated: bool,
}

impl Vehicle {
    pub fn new(params: QuadParams, gains: Gains, state: QuadState) -> Self {
        Vehicle::with_belief(params, params, gains, state)
    }

    /// A vehicle whose controller is tuned for `believed` while it flies as `params`.
    pub fn with_belief(params: QuadParams, believed: QuadParams, gains: Gains, state: QuadState) -> Self {
        Vehicle {
            model: QuadModel::new(params),
            believed: QuadModel::new(believed),
            controller: Controller::new(gains),
            state,
            last: StepInfo::default(),
        }
    }

    pub fn state(&self) -> &QuadState {
        &self.state
    }

    pub fn model(&self) -> &QuadModel {
        &self.model
    }

    pub fn last_step(&self) -> &StepInfo {
        &self.last
    }

    /// Controls towards `reference` and integrates the dynamics over `dt` (RK4).
    pub fn step(&mut self, reference: &Reference, dt: f64) {
        self.step_in_wind(reference, dt, DVec3::ZERO);
    }

    /// [`Vehicle::step`] in a wind of `wind` (NED, m/s) the controller does not know of.
    pub fn step_in_wind(&mut self, reference: &Reference, dt: f64, wind: DVec3) {
        let rotors = self.controller.rotors(&self.believed, &self.state, reference, dt);
        self.state = self.model.step_in_wind(&self.state, &rotors.w, dt, wind);
        self.last = StepInfo { rotors: rotors.w, saturated: rotors.saturated };
    }
}
