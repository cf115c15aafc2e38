//! The radio between the UAVs (the `[comm]` channel model): which broadcasts reach which UAVs,
//! and at which sensing instant.
//!
//! A broadcast sent at physics step s reaches a listener within range (on the true positions at
//! s) unless drawn lost, after the fixed delay plus a uniform jitter, rounded to whole physics
//! steps; the listener hears it at the first sensing instant after s at or past its arrival. So
//! the ideal channel (the default) hears every broadcast at the next instant, as lockstep always
//! did. Every draw is a pure function of the seed, the link and the sending step (`Draw`), so
//! the in-process runner and world-sim hear the same broadcasts whatever order they ask in.
//!
//! Losses are independent, or in bursts: a two-state Gilbert-Elliott channel per link whose
//! long-run loss is `loss` and whose runs of losses last `burst` broadcasts on average.
//!
//! Every UAV is told when an agent is gone (`Radio::gone`: the network's liveliness). With
//! `[comm] hand_over` only (an oracle on the true positions, off by default), a UAV coming into
//! range of a sender is handed the sender's latest plan, as the sender would send it again then
//! (`Radio::hand_over`; through the same channel): a plan need then only go out when it changes
//! (`planner::Rebroadcast::OnChange`). Without it the planners send their plans in force every
//! sampling instant.

use std::collections::BTreeMap;
use std::sync::Arc;

use brain::{Broadcast, Shared};
use glam::DVec3;
use results::RadioCounts;
use scenario::Comm;

use crate::disturbance::{Channel, Draw};
use crate::near::Cells;

/// Where every UAV is at one instant, for the broadcasts sent then: None for one that does not
/// listen (its agent is gone). Indexed in cells of the range, so a broadcast visits the UAVs
/// near its sender rather than all of them.
#[derive(Debug, Clone)]
pub struct Listeners {
    at: Vec<Option<DVec3>>,
    cells: Cells,
    live: usize,
}

impl Listeners {
    fn len(&self) -> usize {
        self.at.len()
    }

    /// Into `out`, ascending: every live listener but `i` within `range` of `here` (`i`'s place);
    /// a distance that is not a number (a vehicle gone non-finite) counts as within.
    fn in_range(&self, i: usize, here: DVec3, range: f64, out: &mut Vec<usize>) {
        self.cells.within(here, range, out);
        out.retain(|&j| j != i && self.at[j].is_some_and(|p| !here.distance(p).gt(&range)));
    }
}

/// A broadcast on its way to one listener.
#[derive(Debug, Clone)]
struct InFlight {
    /// The physics step it arrives at.
    arrive: u64,
    /// The physics step it was sent at.
    sent: u64,
    from: usize,
    /// One broadcast is shared by all its listeners.
    msg: Arc<Shared>,
}

/// The radio of one mission.
#[derive(Debug, Clone)]
pub struct Radio {
    comm: Comm,
    range: f64,
    seed: u64,
    dt: f64,
    /// Per listener, what is on its way to it and what it heard last.
    inboxes: Vec<Inbox>,
    /// Per link (sender, listener): in a run of losses.
    bursting: BTreeMap<(usize, usize), bool>,
    /// Per sender, its latest broadcast and the physics step it went out at (none once gone).
    latest: Vec<Option<(u64, Arc<Shared>)>>,
    counts: RadioCounts,
    /// Scratch for a broadcast's cell query, kept between broadcasts.
    near: Vec<usize>,
}

impl Radio {
    /// `r_comm` is the range unless `comm.range` names one; `dt` is the physics step.
    pub fn new(comm: Comm, r_comm: f64, seed: u64, dt: f64) -> Radio {
        Radio {
            range: comm.range_or(r_comm),
            comm,
            seed,
            dt,
            inboxes: Vec::new(),
            bursting: BTreeMap::new(),
            latest: Vec::new(),
            counts: RadioCounts::default(),
            near: Vec::new(),
        }
    }

    pub fn counts(&self) -> RadioCounts {
        self.counts
    }

    /// The listeners at one instant: every UAV's true position, None for one that does not
    /// listen.
    pub fn listeners(&self, at: Vec<Option<DVec3>>) -> Listeners {
        let cells = Cells::new(at.iter().copied(), self.range);
        let live = at.iter().flatten().count();
        Listeners { at, cells, live }
    }

    /// UAV `from` broadcasts `msg` at physics step `step` to the `listeners` of this instant
    /// (`from` itself is skipped).
    pub fn send(&mut self, step: u64, from: usize, msg: &Arc<Shared>, listeners: &Listeners) {
        let Some(Some(here)) = listeners.at.get(from).copied() else { return };
        if self.latest.len() <= from {
            self.latest.resize(listeners.len(), None);
        }
        self.latest[from] = Some((step, Arc::clone(msg)));
        let mut near = std::mem::take(&mut self.near);
        listeners.in_range(from, here, self.range, &mut near);
        for &to in &near {
            self.offer(Channel::Radio, step, from, to, msg, listeners.len());
        }
        // Every live listener but the sender is in range or counted out of it.
        self.counts.out_of_range += (listeners.live - 1 - near.len()) as u64;
        self.near = near;
    }

    /// Puts `msg` on link (from, to) at `step` through the channel: drawn lost, or queued with its
    /// delay (draws of `channel`). Whether it went.
    fn offer(&mut self, channel: Channel, step: u64, from: usize, to: usize, msg: &Arc<Shared>, n: usize) -> bool {
        let seed = self.seed;
        let draw = |k: usize| Draw { seed, uav: from, step, channel, index: 2 * to + k };
        if self.lost(from, to, draw(0).uniform()) {
            self.counts.lost += 1;
            return false;
        }
        let delay = self.comm.delay + self.comm.jitter * draw(1).uniform();
        let arrive = step + (delay / self.dt).round() as u64;
        if self.inboxes.len() <= to {
            self.inboxes.resize_with(n.max(to + 1), Inbox::default);
        }
        self.inboxes[to].queue.push(InFlight { arrive, sent: step, from, msg: Arc::clone(msg) });
        true
    }

    /// After the instant's broadcasts at `step`: each live UAV that has come within range of a
    /// sender since the last call is handed the sender's latest plan, stamped with this instant
    /// and the sender's position, through the channel (a plan sent at this very step has
    /// reached it already). Each listener's side is found across the threads when `parallel`.
    pub fn hand_over(&mut self, step: u64, listeners: &Listeners, parallel: bool) {
        use rayon::prelude::*;
        let n = listeners.len();
        if self.inboxes.len() < n {
            self.inboxes.resize_with(n, Inbox::default);
        }
        let range = self.range;
        let entered = |(to, inbox): (usize, &mut Inbox)| -> Vec<usize> {
            let Some(Some(here)) = listeners.at.get(to).copied() else {
                inbox.near.clear();
                return Vec::new();
            };
            let mut now = Vec::new();
            listeners.in_range(to, here, range, &mut now);
            let entered = now.iter().copied().filter(|from| inbox.near.binary_search(from).is_err()).collect();
            inbox.near = now;
            entered
        };
        let entered: Vec<Vec<usize>> = if parallel {
            self.inboxes.par_iter_mut().enumerate().map(entered).collect()
        } else {
            self.inboxes.iter_mut().enumerate().map(entered).collect()
        };
        let t = step as f64 * self.dt;
        let mut restamped: BTreeMap<usize, Option<Arc<Shared>>> = BTreeMap::new();
        for (to, froms) in entered.into_iter().enumerate() {
            for from in froms {
                let Some(Some((sent, latest))) = self.latest.get(from) else { continue };
                if *sent >= step {
                    continue;
                }
                let Some(here) = listeners.at[from] else { continue };
                let msg =
                    restamped.entry(from).or_insert_with(|| latest.restamped(t, here.to_array()).map(Arc::new)).clone();
                if let Some(msg) = msg
                    && self.offer(Channel::Handover, step, from, to, &msg, n)
                {
                    self.counts.handed_over += 1;
                }
            }
        }
    }

    /// UAV `from`'s agent is gone at `step`: every other UAV is told so at the next instant
    /// (`gone`, a `Broadcast::Gone`), whatever the range and the channel: it is the network's
    /// liveliness, as Zenoh's would be. Its latest plan is handed to nobody from now on.
    pub fn gone(&mut self, step: u64, from: usize, gone: Broadcast, n: usize) {
        if let Some(latest) = self.latest.get_mut(from) {
            *latest = None;
        }
        if self.inboxes.len() < n {
            self.inboxes.resize_with(n, Inbox::default);
        }
        let msg = Arc::new(Shared::new(gone));
        for (to, inbox) in self.inboxes.iter_mut().enumerate() {
            if to != from {
                inbox.queue.push(InFlight { arrive: step, sent: step, from, msg: Arc::clone(&msg) });
                self.counts.gone_notices += 1;
            }
        }
    }

    /// Whether the broadcast on link (from, to) with draw `u` is lost; moves the link's state.
    fn lost(&mut self, from: usize, to: usize, u: f64) -> bool {
        let loss = self.comm.loss;
        if loss == 0.0 {
            return false;
        }
        let Some(burst) = self.comm.burst else { return u < loss };
        // Stationary bad fraction loss, mean bad run burst (`Comm::check` keeps p_enter <= 1).
        let (p_enter, p_leave) = (loss / (burst * (1.0 - loss)), 1.0 / burst);
        let bad = self.bursting.entry((from, to)).or_insert(false);
        *bad = if *bad { u >= p_leave } else { u < p_enter };
        *bad
    }

    /// What UAV `to` hears at the sensing instant of physics step `step`: what was sent before
    /// `step` and has arrived by it, in sender order, oldest first. A broadcast older than one
    /// already heard from the same sender is late and dropped.
    pub fn take(&mut self, step: u64, to: usize) -> Vec<Arc<Shared>> {
        let Some(inbox) = self.inboxes.get_mut(to) else { return Vec::new() };
        let taken = inbox.take(step);
        self.counted(taken)
    }

    /// [`Radio::take`] for every one of `n` UAVs, across the threads when `parallel`: each
    /// listener's queue is its own, so the order does not matter.
    pub fn take_all(&mut self, step: u64, n: usize, parallel: bool) -> Vec<Vec<Arc<Shared>>> {
        use rayon::prelude::*;
        let mut taken: Vec<Taken> = if parallel {
            self.inboxes.par_iter_mut().map(|inbox| inbox.take(step)).collect()
        } else {
            self.inboxes.iter_mut().map(|inbox| inbox.take(step)).collect()
        };
        // Nobody has been sent anything yet: every inbox is still empty.
        taken.resize_with(n.max(taken.len()), Taken::default);
        taken.into_iter().map(|t| self.counted(t)).collect()
    }

    fn counted(&mut self, taken: Taken) -> Vec<Arc<Shared>> {
        self.counts.late += taken.late;
        self.counts.delivered +=
            taken.heard.iter().filter(|m| !matches!(m.broadcast(), Broadcast::Gone { .. })).count() as u64;
        taken.heard
    }

    /// The sending step of the oldest broadcast still on its way to anyone: no later instant
    /// hears one sent before it. None when nothing is on its way.
    pub fn oldest_in_flight(&self) -> Option<u64> {
        self.inboxes.iter().flat_map(|inbox| inbox.queue.iter().map(|f| f.sent)).min()
    }

    /// UAV `to` stops listening (its agent is gone): what is on its way to it is dropped, and a
    /// restarted agent starts afresh.
    pub fn forget(&mut self, to: usize) {
        if let Some(inbox) = self.inboxes.get_mut(to) {
            *inbox = Inbox::default();
        }
    }
}

/// What one listener heard at an instant, and how many broadcasts came late.
#[derive(Debug, Default)]
struct Taken {
    heard: Vec<Arc<Shared>>,
    late: u64,
}

/// One listener's side of the radio: its own, so that all of them are emptied at once.
#[derive(Debug, Clone, Default)]
struct Inbox {
    /// What is on its way to it.
    queue: Vec<InFlight>,
    /// Per sender, the sending step of the newest broadcast it heard from it.
    newest: BTreeMap<usize, u64>,
    /// The senders within range at the last hand-over, in order.
    near: Vec<usize>,
}

impl Inbox {
    /// What has arrived by `step` and was sent before it ([`Radio::take`]).
    fn take(&mut self, step: u64) -> Taken {
        let mut ready: Vec<InFlight> = self.queue.extract_if(.., |f| f.arrive <= step && f.sent < step).collect();
        ready.sort_by_key(|f| (f.from, f.sent));
        let mut taken = Taken { heard: Vec::with_capacity(ready.len()), late: 0 };
        for f in ready {
            let last = self.newest.entry(f.from).or_insert(0);
            if f.sent < *last {
                taken.late += 1;
                continue;
            }
            *last = f.sent;
            taken.heard.push(f.msg);
        }
        taken
    }
}

#[cfg(test)]
mod tests {
    use planner::PlanMessage;

    use super::*;

    fn plan(id: u32, t: f64) -> Arc<Shared> {
        Arc::new(Shared::new(Broadcast::Plan(PlanMessage {
            id,
            version: 1,
            t,
            position: [0.0; 3],
            segments: Vec::new(),
        })))
    }

    fn three() -> Vec<Option<DVec3>> {
        vec![Some(DVec3::ZERO), Some(DVec3::new(30.0, 0.0, 0.0)), Some(DVec3::new(60.0, 0.0, 0.0))]
    }

    #[test]
    fn the_ideal_channel_delivers_within_range_at_the_next_instant() {
        let mut r = Radio::new(Comm::default(), 40.0, 1, 0.001);
        r.send(0, 0, &plan(1, 0.0), &r.listeners(three()));
        assert!(r.take(0, 1).is_empty(), "not at the instant it was sent");
        assert_eq!(r.take(100, 1), vec![plan(1, 0.0)]);
        assert!(r.take(100, 2).is_empty(), "60 m is beyond 40 m");
        let c = r.counts();
        assert_eq!((c.delivered, c.out_of_range, c.lost, c.late), (1, 1, 0, 0));
    }

    #[test]
    fn a_delay_is_whole_physics_steps_heard_at_the_first_instant_after() {
        let comm = Comm { delay: 0.25, ..Comm::default() };
        let mut r = Radio::new(comm, 100.0, 1, 0.001);
        r.send(0, 0, &plan(1, 0.0), &r.listeners(three()));
        assert!(r.take(200, 1).is_empty());
        assert_eq!(r.take(300, 1).len(), 1, "arrived at step 250, heard at the instant of 300");
    }

    #[test]
    fn losses_have_their_rate_and_are_the_same_in_any_order() {
        let comm = Comm { loss: 0.3, ..Comm::default() };
        let positions = vec![Some(DVec3::ZERO); 6];
        let run = |order: &[usize]| {
            let mut r = Radio::new(comm, 40.0, 7, 0.001);
            let mut heard = Vec::new();
            for k in 0..500u64 {
                for &from in order {
                    r.send(k * 100, from, &plan(from as u32, k as f64), &r.listeners(positions.clone()));
                }
                for to in 0..6 {
                    heard.push((to, r.take(k * 100 + 100, to)));
                }
            }
            (heard, r.counts())
        };
        let (a, ca) = run(&[0, 1, 2, 3, 4, 5]);
        let (b, cb) = run(&[5, 3, 1, 0, 2, 4]);
        assert_eq!((a, ca), (b, cb));
        let rate = ca.lost as f64 / (ca.lost + ca.delivered) as f64;
        assert!((rate - 0.3).abs() < 0.02, "{rate}");
    }

    #[test]
    fn bursts_keep_the_rate_and_lengthen_the_runs() {
        let comm = Comm { loss: 0.3, burst: Some(4.0), ..Comm::default() };
        let positions = vec![Some(DVec3::ZERO); 2];
        let mut r = Radio::new(comm, 40.0, 3, 0.001);
        let mut runs = Vec::new();
        let mut run = 0;
        for k in 0..20_000u64 {
            r.send(k * 100, 0, &plan(1, k as f64), &r.listeners(positions.clone()));
            if r.take(k * 100 + 100, 1).is_empty() {
                run += 1;
            } else if run > 0 {
                runs.push(run);
                run = 0;
            }
        }
        let c = r.counts();
        let rate = c.lost as f64 / (c.lost + c.delivered) as f64;
        let mean = runs.iter().sum::<u32>() as f64 / runs.len() as f64;
        assert!((rate - 0.3).abs() < 0.03, "{rate}");
        assert!((mean - 4.0).abs() < 0.4, "{mean}");
    }

    #[test]
    fn jitter_reorders_and_the_older_broadcast_is_late() {
        let comm = Comm { jitter: 0.5, ..Comm::default() };
        let positions = vec![Some(DVec3::ZERO); 2];
        let mut r = Radio::new(comm, 40.0, 11, 0.001);
        for k in 0..200u64 {
            r.send(k * 100, 0, &plan(1, k as f64 * 0.1), &r.listeners(positions.clone()));
        }
        let mut last = -1.0;
        for k in 1..300u64 {
            for b in r.take(k * 100, 1) {
                assert!(b.broadcast().t() > last, "never older than one heard");
                last = b.broadcast().t();
            }
        }
        let c = r.counts();
        assert!(c.late > 0 && c.delivered + c.late == 200, "{c:?}");
    }

    #[test]
    fn taking_for_all_listeners_at_once_hears_what_each_would_alone() {
        let comm = Comm { loss: 0.2, jitter: 0.3, burst: Some(3.0), ..Comm::default() };
        let mut next = crate::near::uniform(9, -60.0, 60.0);
        let at: Vec<Option<DVec3>> = (0..40).map(|_| Some(DVec3::new(next(), next(), 0.0))).collect();
        let run = |how: u8| {
            let mut r = Radio::new(comm, 50.0, 5, 0.001);
            let mut heard = Vec::new();
            for k in 0..60u64 {
                let listeners = r.listeners(at.clone());
                for from in 0..at.len() {
                    r.send(k * 100, from, &plan(from as u32, k as f64 * 0.1), &listeners);
                }
                let step = k * 100 + 100;
                heard.push(match how {
                    0 => (0..at.len()).map(|to| r.take(step, to)).collect(),
                    1 => r.take_all(step, at.len(), false),
                    _ => r.take_all(step, at.len(), true),
                });
            }
            (heard, r.counts())
        };
        let one_by_one = run(0);
        assert!(one_by_one.1.late > 0 && one_by_one.1.lost > 0, "{:?}", one_by_one.1);
        assert_eq!(run(1), one_by_one);
        assert_eq!(run(2), one_by_one);
    }

    #[test]
    fn a_uav_coming_into_range_is_handed_the_latest_plan_as_sent_again_then() {
        let mut r = Radio::new(Comm::default(), 40.0, 1, 0.001);
        // UAV 2, 60 m away, is out of range when UAV 0 sends at step 0.
        let at0 = r.listeners(three());
        r.send(0, 0, &plan(1, 0.0), &at0);
        r.hand_over(0, &at0, false);
        assert_eq!(r.take(100, 1).len(), 1);
        assert!(r.take(100, 2).is_empty());
        // At step 100 it is 35 m away: handed the plan, stamped 0.1 s and where UAV 0 is then.
        let near =
            vec![Some(DVec3::new(5.0, 0.0, 0.0)), Some(DVec3::new(30.0, 0.0, 0.0)), Some(DVec3::new(40.0, 0.0, 0.0))];
        r.hand_over(100, &r.listeners(near.clone()), false);
        let heard = r.take(200, 2);
        let [b] = heard.as_slice() else { panic!("{heard:?}") };
        let Broadcast::Plan(m) = b.broadcast() else { panic!("{b:?}") };
        assert!((m.t - 0.1).abs() < 1e-12 && m.position == [5.0, 0.0, 0.0], "{m:?}");
        assert!(r.take(200, 1).is_empty(), "UAV 1 stayed in range: it has the plan");
        // Nothing more while it stays in range; handed again once out of it and back.
        r.hand_over(200, &r.listeners(near.clone()), false);
        assert!(r.take(300, 2).is_empty());
        r.hand_over(300, &r.listeners(three()), false);
        r.hand_over(400, &r.listeners(near), false);
        assert_eq!(r.take(500, 2).len(), 1);
        let c = r.counts();
        assert_eq!((c.handed_over, c.delivered), (2, 3));
    }

    #[test]
    fn every_uav_hears_that_an_agent_is_gone_and_nobody_is_handed_its_plan() {
        let mut r = Radio::new(Comm { delay: 0.5, ..Comm::default() }, 40.0, 1, 0.001);
        let at0 = r.listeners(three());
        r.send(0, 0, &plan(1, 0.0), &at0);
        r.hand_over(0, &at0, false);
        // Gone at step 100, before its plan (500 ms on the way) arrives: the plan comes late.
        r.gone(100, 0, Broadcast::Gone { id: 1, t: 0.1 }, 3);
        assert!(r.take(100, 2).is_empty(), "told at the next instant");
        for to in [1, 2] {
            let heard = r.take(200, to);
            assert!(
                matches!(heard.as_slice(), [b] if *b.broadcast() == Broadcast::Gone { id: 1, t: 0.1 }),
                "{heard:?}"
            );
        }
        assert!(r.take(600, 1).is_empty(), "older than the notice");
        r.hand_over(
            600,
            &r.listeners(vec![Some(DVec3::ZERO), Some(DVec3::new(30.0, 0.0, 0.0)), Some(DVec3::X)]),
            false,
        );
        assert!(r.take(700, 2).is_empty(), "a gone sender's plan is handed to nobody");
        let c = r.counts();
        assert_eq!((c.gone_notices, c.delivered, c.late), (2, 0, 1));
    }

    #[test]
    fn a_listener_that_is_gone_gets_nothing_and_a_silent_sender_sends_nothing() {
        let mut r = Radio::new(Comm { delay: 1.0, ..Comm::default() }, 40.0, 1, 0.001);
        r.send(0, 0, &plan(1, 0.0), &r.listeners(three()));
        r.forget(1);
        assert!(r.take(2000, 1).is_empty());
        r.send(0, 0, &plan(1, 0.0), &r.listeners(vec![None, Some(DVec3::ZERO)]));
        assert!(r.take(2000, 1).is_empty());
    }

    #[test]
    fn a_broadcast_reaches_exactly_the_listeners_within_range_wherever_they_are() {
        let mut next = crate::near::uniform(3, -150.0, 150.0);
        let mut at: Vec<Option<DVec3>> = (0..300).map(|_| Some(DVec3::new(next(), next(), next() * 0.1))).collect();
        at[4] = None;
        at[8] = Some(DVec3::new(f64::NAN, 0.0, 0.0));
        let mut r = Radio::new(Comm::default(), 40.0, 1, 0.001);
        let listeners = r.listeners(at.clone());
        for from in 0..at.len() {
            r.send(0, from, &plan(from as u32, 0.0), &listeners);
        }
        let (mut delivered, mut out) = (0, 0);
        for (to, there) in at.iter().enumerate() {
            let heard: Vec<u32> = r.take(100, to).iter().map(|b| b.broadcast().sender()).collect();
            let expected: Vec<u32> = match there {
                None => Vec::new(),
                Some(there) => (0..at.len())
                    .filter(|&from| from != to)
                    .filter_map(|from| at[from].map(|here| (from, here)))
                    .filter(|(_, here)| {
                        let near = !here.distance(*there).gt(&40.0);
                        out += usize::from(!near);
                        near
                    })
                    .map(|(from, _)| from as u32)
                    .collect(),
            };
            delivered += expected.len();
            assert_eq!(heard, expected, "listener {to}");
        }
        let c = r.counts();
        assert_eq!((c.delivered, c.out_of_range), (delivered as u64, out as u64));
    }
}
