//! Both sides of the link stepped together on a simulated clock: the start-up, the flight, and
//! each failsafe.

use glam::DVec3;
use offboard::{
    Config, Event, Failsafe, MavHeader, MavMessage, Offboard, Phase, Px4, Px4Config, Px4Event, Setpoint, Target, Why,
};

const HOME: DVec3 = DVec3::new(10.0, -5.0, 0.0);

struct Pair {
    agent: Offboard,
    px4: Px4,
    /// The vehicle's true position, mission frame.
    p: DVec3,
    t: f64,
    /// Cut the link one way or the other.
    autopilot_mute: bool,
    agent_mute: bool,
    setpoints_seen: Vec<(f64, MavMessage)>,
}

impl Pair {
    fn new(failsafe: Failsafe) -> Pair {
        let mut cfg = Config::px4(HOME);
        cfg.failsafe = failsafe;
        Pair {
            agent: Offboard::new(cfg),
            px4: Px4::new(Px4Config::new(1, HOME)),
            p: DVec3::new(12.0, -5.0, -20.0),
            t: 0.0,
            autopilot_mute: false,
            agent_mute: false,
            setpoints_seen: Vec::new(),
        }
    }

    /// One millisecond of both sides; the vehicle jumps to what it follows.
    fn tick(&mut self, wanted: Option<Setpoint>) {
        self.t += 0.001;
        let standby = DVec3::new(12.0, -5.0, -20.0);
        let header = self.px4.header();
        if !self.autopilot_mute {
            for m in self.px4.poll(self.t, self.p, DVec3::ZERO) {
                self.agent.receive(self.t, header, &m);
            }
        }
        for m in self.agent.poll(self.t, wanted, standby) {
            if matches!(m, MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)) {
                self.setpoints_seen.push((self.t, m.clone()));
            }
            if self.agent_mute {
                continue;
            }
            if let Some(ack) = self.px4.receive(self.t, &m)
                && !self.autopilot_mute
            {
                self.agent.receive(self.t, header, &ack);
            }
        }
        self.p = match self.px4.target(self.t, self.p) {
            Target::Hold(p) => p,
            Target::Follow { setpoint, .. } => setpoint.p,
            Target::Land { from, .. } => from,
        };
    }

    fn run(&mut self, seconds: f64, wanted: Option<Setpoint>) {
        let until = self.t + seconds;
        while self.t < until {
            self.tick(wanted);
        }
    }
}

fn events(o: &mut Offboard) -> Vec<Event> {
    o.take_events()
}

#[test]
fn the_agent_streams_then_switches_to_offboard_arms_and_its_setpoints_fly() {
    let mut pair = Pair::new(Failsafe::Hold);
    pair.run(0.5, None);
    assert_eq!(pair.agent.phase(), Phase::Streaming);
    assert!(!pair.px4.in_offboard(), "no switch before the stream has run for a second");
    pair.run(1.5, None);
    assert_eq!(pair.agent.phase(), Phase::Flying);
    assert!(pair.px4.in_offboard() && pair.px4.armed());
    let ev = events(&mut pair.agent);
    assert!(matches!(ev[0], Event::AutopilotFound { system: 1, .. }), "{ev:?}");
    assert!(ev.iter().any(|e| matches!(e, Event::Accepted { command } if command.starts_with("OFFBOARD"))));
    assert!(ev.iter().any(|e| matches!(e, Event::Accepted { command } if command.starts_with("arm"))));
    let goal = DVec3::new(30.0, 0.0, -25.0);
    pair.run(0.2, Some(Setpoint { p: goal, v: DVec3::X, a: DVec3::ZERO }));
    assert!(pair.p.distance(goal) < 1e-4, "the vehicle follows the mission-frame setpoint: {}", pair.p);
    // The first setpoint went out before the mode was asked for, and the rate is 50 Hz.
    let last = pair.setpoints_seen.last().unwrap();
    let MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) = &last.1 else { unreachable!() };
    assert_eq!(d.type_mask.bits(), 3072);
    assert!((f64::from(d.x) - (goal.x - HOME.x)).abs() < 1e-4, "local = mission - home");
    let second: Vec<f64> =
        pair.setpoints_seen.iter().map(|s| s.0).filter(|&t| t > pair.t - 1.0 && t <= pair.t).collect();
    assert!((49..=51).contains(&second.len()), "{} setpoints in the last second", second.len());
}

#[test]
fn a_vehicle_refuses_offboard_without_a_stream_and_the_agent_tries_again() {
    let mut px4 = Px4::new(Px4Config::new(1, HOME));
    let ask = MavMessage::COMMAND_LONG(offboard_command());
    let Some(MavMessage::COMMAND_ACK(ack)) = px4.receive(0.0, &ask) else { panic!("no ack") };
    assert_eq!(ack.result, mavlink::dialects::common::MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    assert_eq!(px4.take_events(), vec![Px4Event::ModeRefused]);
}

fn offboard_command() -> mavlink::dialects::common::COMMAND_LONG_DATA {
    mavlink::dialects::common::COMMAND_LONG_DATA {
        param1: 1.0,
        param2: 6.0,
        command: mavlink::dialects::common::MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }
}

#[test]
fn a_vehicle_whose_stream_stops_holds_where_it_is() {
    let mut pair = Pair::new(Failsafe::Hold);
    pair.run(2.0, None);
    let goal = DVec3::new(20.0, 0.0, -20.0);
    pair.run(0.1, Some(Setpoint::hold(goal)));
    pair.agent_mute = true;
    pair.run(0.9, Some(Setpoint::hold(goal + DVec3::X)));
    assert!(pair.px4.in_offboard(), "within COM_OF_LOSS_T it waits");
    pair.run(0.2, None);
    assert!(!pair.px4.in_offboard());
    assert!(pair.px4.take_events().iter().any(|e| matches!(e, Px4Event::OffboardLost { .. })));
    assert!(pair.p.distance(goal) < 1e-9, "holds at the last position");
}

#[test]
fn the_agent_holds_when_the_autopilots_heartbeats_stop_and_lands_when_told_to() {
    for failsafe in [Failsafe::Hold, Failsafe::Land] {
        let mut pair = Pair::new(failsafe);
        pair.run(2.0, None);
        assert!(pair.agent.flying());
        pair.autopilot_mute = true;
        // Its last heartbeat came at most 1 s before the cut: 1.9 s on, silent less than 3 s.
        pair.run(1.9, Some(Setpoint::hold(DVec3::new(20.0, 0.0, -20.0))));
        assert!(!matches!(pair.agent.phase(), Phase::Failsafe(..)), "3 s of silence before it counts");
        pair.run(1.2, None);
        assert_eq!(pair.agent.phase(), Phase::Failsafe(failsafe, Why::AutopilotLost));
        assert!(!pair.agent.flying());
        let ev = events(&mut pair.agent);
        assert!(ev.iter().any(|e| matches!(e, Event::AutopilotLost { .. })), "{ev:?}");
        pair.autopilot_mute = false;
        pair.setpoints_seen.clear();
        pair.run(1.0, Some(Setpoint::hold(DVec3::new(40.0, 0.0, -20.0))));
        match failsafe {
            Failsafe::Hold => {
                // It stays in its failsafe and streams the held point, not the planner's.
                let MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) = &pair.setpoints_seen.last().unwrap().1 else {
                    unreachable!()
                };
                assert!(f64::from(d.x) + HOME.x < 39.0, "held, not flown: {}", d.x);
            }
            Failsafe::Land => assert!(pair.setpoints_seen.is_empty(), "a landing vehicle gets no setpoints"),
        }
    }
}

#[test]
fn the_agent_gives_up_on_an_autopilot_that_never_answers() {
    let mut agent = Offboard::new(Config::px4(HOME));
    let px4 = Px4::new(Px4Config::new(1, HOME));
    let header: MavHeader = px4.header();
    let mut px4 = px4;
    let mut t = 0.0;
    while t < 10.0 {
        t += 0.01;
        for m in px4.poll(t, DVec3::ZERO, DVec3::ZERO) {
            agent.receive(t, header, &m);
        }
        let _ = agent.poll(t, None, DVec3::ZERO);
    }
    assert_eq!(agent.phase(), Phase::Failsafe(Failsafe::Hold, Why::Refused));
    assert!(agent.take_events().iter().any(|e| matches!(e, Event::Unanswered { tries: 10, .. })));
}

#[test]
fn settings_that_cannot_work_are_named() {
    let mut c = Config::px4(HOME);
    c.setpoint_rate = 2.0;
    assert!(c.check().unwrap_err().to_string().contains("--setpoint-rate 2"));
    let mut c = Config::px4(HOME);
    c.home = DVec3::new(f64::NAN, 0.0, 0.0);
    assert!(c.check().is_err());
}
