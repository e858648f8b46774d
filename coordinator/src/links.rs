//! The link model applied between the vehicles and the coordinator
//! (docs/comms.md, "Applying it"), by the launcher's reference loop and by
//! the coordinator process alike, so that both make the same calls in the
//! same order: every receiver holds each message until the model's arrival time
//! and never sees what the model drops. Vehicles report in their TDMA slot
//! (or at their ALOHA time); the coordinator works from the newest report of
//! each vehicle, propagated as a unicycle at its reported speed and turn
//! rate to the current time, and forgets a vehicle that missed three
//! consecutive sends (silent for three cycles and a packet's delay) unless
//! the other vehicles, which overhear every report, say in their own
//! reports' heard bits that they heard it;
//! the coordinator broadcasts in its slot, and each vehicle follows the
//! newest setpoint it has, its leader point propagated at the leader's
//! velocity from the broadcast's time stamp. With `coordination =
//! "naive"` neither propagates: the newest message is used as it stands.
//!
//! Only used with `[comms] model = "acoustic"`; the ideal model never
//! builds one, so ideal runs are today's, tick for tick.

use crate::{Coordinator, Report, Status};
use fleet_common::comms::{Delivery, Drop, Link, Message, Node, Transmission};
use fleet_common::control::Setpoint;
use fleet_common::geom::wrap_angle;
use fleet_common::scenario::{Access, Coordination, Scenario};
use fleet_common::Vec2;

/// What the coordinator last heard from a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Heard {
    /// Time of the reading, s.
    time: f64,
    pos: Vec2,
    theta: f64,
    v: f64,
    omega: f64,
    measurement: Option<f64>,
}

/// Heard bits as the coordinator reads them: (vehicle, the time it was
/// alive at).
type Vouch = Vec<(usize, f64)>;

/// ALOHA: the packet id and the receiver's index in it, to check for a
/// collision at arrival; `None` under TDMA and between co-located nodes.
type Check = Option<(u64, usize)>;

/// A vehicle's view of one broadcast entry.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Held {
    /// Time the coordinator computed it, s.
    time: f64,
    setpoint: Setpoint,
    /// The leader's turn rate then (the broadcast's turn-rate field), rad/s.
    turn: f64,
}

/// Over how long the coordinator measures a leader's turn rate, s: the
/// heading of its velocity changes from tick to tick by the formation
/// control's own corrections as well.
const TURN_WINDOW: f64 = 5.0;
/// The broadcast's turn-rate field holds ±0.64 rad/s.
const TURN_MAX: f64 = 0.64;

/// One vehicle at a tick: what the water knows of it (where it truly is,
/// for the ranges) and what its report says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub alive: bool,
    /// Where it is (the ranges of its packets are measured from here).
    pub pos: Vec2,
    /// Where it thinks it is: the position its report carries (`pos`
    /// without navigation error).
    pub located: Vec2,
    pub theta: f64,
    /// The command applied over the last tick.
    pub v: f64,
    pub omega: f64,
    pub measurement: Option<f64>,
}

/// Counts of packets, for the summary line of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    pub reports_sent: u64,
    pub reports_received: u64,
    pub broadcasts: u64,
    pub setpoints_received: u64,
    pub lost: u64,
    pub out_of_range: u64,
    pub collisions: u64,
    /// Reports overheard by other vehicles (relayed as heard bits).
    pub overheard: u64,
}

/// The links between the vehicles and the coordinator of one run.
#[derive(Debug)]
pub struct Links {
    pub link: Link,
    dt: f64,
    n: usize,
    /// Reports in flight: arrival, vehicle, content, the vehicles its heard
    /// bits vouch for with the time each was alive at, and (ALOHA) the
    /// packet and receiver to check for collisions at arrival.
    to_coordinator: Vec<(f64, usize, Heard, Vouch, Check)>,
    /// Reports in flight to the vehicles that overhear them: arrival,
    /// listener, sender, the report's time, the collision check.
    to_listeners: Vec<(f64, usize, usize, f64, Check)>,
    /// `overheard[k][j]`: the newest time stamp of vehicle j's report that
    /// vehicle k has received.
    overheard: Vec<Vec<f64>>,
    /// Time of each vehicle's previous report.
    last_send: Vec<f64>,
    /// The newest time some other vehicle's heard bits show vehicle j alive
    /// at, at the coordinator.
    vouched: Vec<f64>,
    /// The sends' period (the TDMA cycle, or two ALOHA intervals), s.
    period: f64,
    heard: Vec<Option<Heard>>,
    fresh: Vec<bool>,
    to_vehicle: Vec<Vec<(f64, Held, Check)>>,
    /// ALOHA: every recent packet, by id, for the collision check.
    history: std::collections::VecDeque<(u64, Transmission)>,
    next_id: u64,
    /// Longest packet plus its flight over `max_range`, s.
    overlap: f64,
    held: Vec<Option<Held>>,
    /// Each vehicle's leader headings over the last [`TURN_WINDOW`] at the
    /// coordinator: (time, heading of the leader's velocity).
    headings: Vec<std::collections::VecDeque<(f64, f64)>>,
    /// A vehicle unheard for longer than this is left out, s.
    pub silence: f64,
    pub stats: LinkStats,
    /// `coordination = "naive"`: messages are used as they stand, never
    /// propagated from their time stamps.
    naive: bool,
}

/// Pose after moving at `v`, `omega` for `t` seconds from `(p, theta)`.
fn propagate(p: Vec2, theta: f64, v: f64, omega: f64, t: f64) -> (Vec2, f64) {
    if t <= 0.0 {
        return (p, theta);
    }
    let th = theta + omega * t;
    let d = if omega.abs() < 1e-9 {
        Vec2::new(theta.cos(), theta.sin()) * (v * t)
    } else {
        Vec2::new(th.sin() - theta.sin(), theta.cos() - th.cos()) * (v / omega)
    };
    (p + d, wrap_angle(th))
}

impl Links {
    /// The links of an acoustic scenario, or `None` for ideal links.
    /// `start` is every vehicle at time `t0` (its deployment at 0: the
    /// coordinator knows where it put them; a restarted coordinator
    /// starts from where they are).
    pub fn new(sc: &Scenario, start: &[Truth], t0: f64) -> Option<Links> {
        let link = Link::new(sc);
        if link.is_ideal() {
            return None;
        }
        let n = sc.vehicles;
        let period = match link.access {
            Access::Tdma => link.cycle(),
            Access::Aloha => 2.0 * link.aloha_interval,
        };
        Some(Links {
            dt: sc.dt,
            n,
            to_coordinator: Vec::new(),
            to_listeners: Vec::new(),
            overheard: vec![vec![f64::NEG_INFINITY; n]; n],
            last_send: vec![f64::NEG_INFINITY; n],
            vouched: vec![f64::NEG_INFINITY; n],
            period,
            heard: start
                .iter()
                .map(|s| {
                    Some(Heard {
                        time: t0,
                        pos: s.located,
                        theta: s.theta,
                        v: 0.0,
                        omega: 0.0,
                        measurement: None,
                    })
                })
                .collect(),
            fresh: vec![false; n],
            to_vehicle: vec![Vec::new(); n],
            history: std::collections::VecDeque::new(),
            next_id: 0,
            overlap: link
                .packet_time(Message::Setpoints { vehicles: n })
                .max(link.packet_time(Message::Report { vehicles: n }))
                + link.max_range / link.sound_speed,
            held: vec![None; n],
            headings: vec![std::collections::VecDeque::new(); n],
            // Three missed sends: three periods after the last report's
            // reading, plus the time the fourth report takes to arrive.
            silence: 3.0 * period
                + link.packet_time(Message::Report { vehicles: n })
                + link.max_range / link.sound_speed
                + sc.dt,
            stats: LinkStats::default(),
            naive: sc.comms.coordination == Coordination::Naive,
            link,
        })
    }

    /// Whether `node`'s send time falls in tick `tick`.
    fn sends_at(&self, node: Node, tick: u64) -> bool {
        let t0 = tick as f64 * self.dt - 0.5 * self.dt;
        self.link
            .next_slot(node, t0)
            .is_some_and(|s| s < t0 + self.dt)
    }

    /// Keeps an ALOHA packet for the collision checks; its id.
    fn remember(&mut self, tx: &Transmission) -> Option<u64> {
        if self.link.access != Access::Aloha {
            return None;
        }
        let id = self.next_id;
        self.next_id += 1;
        self.history.push_back((id, tx.clone()));
        let keep = tx.time - 2.0 * self.overlap - self.dt;
        while self.history.front().is_some_and(|(_, h)| h.time < keep) {
            self.history.pop_front();
        }
        Some(id)
    }

    /// Whether ALOHA packet `id` collided at its receiver `ri` (decided at
    /// its arrival, when every packet that can overlap it has been sent).
    fn collided(&self, id: u64, ri: usize) -> bool {
        let Some((_, tx)) = self.history.iter().find(|(k, _)| *k == id) else {
            return false;
        };
        let (ids, batch): (Vec<u64>, Vec<Transmission>) = self
            .history
            .iter()
            .filter(|(k, h)| *k == id || (h.time - tx.time).abs() <= self.overlap)
            .map(|(k, h)| (*k, h.clone()))
            .unzip();
        let pos = ids.iter().position(|k| *k == id).unwrap_or(0);
        self.link.resolve(&batch)[pos][ri] == Delivery::Dropped(Drop::Collision)
    }

    fn count(&mut self, d: Delivery) {
        match d {
            Delivery::Arrives(_) => {}
            Delivery::Dropped(Drop::Lost) => self.stats.lost += 1,
            Delivery::Dropped(Drop::OutOfRange) => self.stats.out_of_range += 1,
            Delivery::Dropped(Drop::Collision) => self.stats.collisions += 1,
        }
    }

    /// Where the coordinator is, given every vehicle's truth.
    fn coordinator_at(&self, truth: &[Truth]) -> Vec2 {
        let positions: Vec<Vec2> = truth.iter().map(|s| s.pos).collect();
        self.link
            .coordinator_position(&positions)
            .unwrap_or_else(Vec2::zeros)
    }

    /// The reports the coordinator has at tick `tick`, from every vehicle's
    /// truth (its own report, if it sends at this tick).
    pub fn reports(&mut self, tick: u64, truth: &[Truth]) -> Vec<Report> {
        let t = tick as f64 * self.dt;
        let coord = self.coordinator_at(truth);
        let eps = 1e-9 * self.dt;
        self.overhear(t, eps);
        let txs = self.report_transmissions(tick, t, truth, coord);
        self.deliver_reports(txs);
        self.receive_reports(t, eps);
        self.newest_reports(t)
    }

    /// What the vehicles overheard of each other by time `t` (within
    /// `eps`): every report that reached a listener without colliding
    /// dates its sender in the listener's `overheard`.
    fn overhear(&mut self, t: f64, eps: f64) {
        let mut pending = std::mem::take(&mut self.to_listeners);
        pending.retain(|&(arrival, k, j, time, check)| {
            if arrival > t + eps {
                return true;
            }
            if !check.is_some_and(|(id, ri)| self.collided(id, ri)) {
                self.overheard[k][j] = self.overheard[k][j].max(time);
                self.stats.overheard += 1;
            }
            false
        });
        self.to_listeners = pending;
    }

    /// The reports the live vehicles send at tick `tick` (time `t`), each
    /// with what it says, its heard bits and its packet (to the coordinator
    /// at `coord` and every vehicle away from it); a vehicle that carries
    /// the coordinator hands its report over at once instead.
    fn report_transmissions(
        &mut self,
        tick: u64,
        t: f64,
        truth: &[Truth],
        coord: Vec2,
    ) -> Vec<(usize, Heard, Vouch, Transmission)> {
        let mut txs = Vec::new();
        for (i, s) in truth.iter().enumerate() {
            if !s.alive {
                continue;
            }
            let heard = Heard {
                time: t,
                pos: s.located,
                theta: s.theta,
                v: s.v,
                omega: s.omega,
                measurement: s.measurement,
            };
            if self.link.colocated(Node::Vehicle(i), Node::Coordinator) {
                self.to_coordinator.push((t, i, heard, Vec::new(), None));
                continue;
            }
            if !self.sends_at(Node::Vehicle(i), tick) {
                continue;
            }
            self.stats.reports_sent += 1;
            let vouch = self.heard_bits(i, t);
            self.last_send[i] = t;
            let receivers = self.report_receivers(i, truth, coord);
            txs.push((
                i,
                heard,
                vouch,
                Transmission {
                    sender: Node::Vehicle(i),
                    from: s.pos,
                    time: t,
                    seq: tick,
                    message: Message::Report { vehicles: self.n },
                    receivers,
                },
            ));
        }
        txs
    }

    /// Heard bits of vehicle `i`'s report at time `t`: the vehicles whose
    /// report it received since its own previous report. Under TDMA the
    /// coordinator knows the one slot of vehicle j in between, so the bit
    /// dates j's report exactly; under ALOHA only to within a period.
    fn heard_bits(&self, i: usize, t: f64) -> Vouch {
        let since = self.last_send[i];
        let tdma = self.link.access == Access::Tdma;
        (0..self.n)
            .filter(|&j| j != i && self.overheard[i][j] > since)
            .map(|j| {
                (
                    j,
                    if tdma {
                        self.overheard[i][j]
                    } else {
                        t - self.period
                    },
                )
            })
            .collect()
    }

    /// The receivers of vehicle `i`'s report: the coordinator at `coord`,
    /// then every other live vehicle away from the coordinator (they
    /// overhear it), each where it truly is.
    fn report_receivers(&self, i: usize, truth: &[Truth], coord: Vec2) -> Vec<(Node, Vec2)> {
        let mut receivers = vec![(Node::Coordinator, coord)];
        receivers.extend(
            (0..self.n)
                .filter(|&k| {
                    k != i
                        && truth[k].alive
                        && !self.link.colocated(Node::Vehicle(k), Node::Coordinator)
                })
                .map(|k| (Node::Vehicle(k), truth[k].pos)),
        );
        receivers
    }

    /// Everything that has reached the coordinator by time `t` (within
    /// `eps`): a report that collided is taken back from the count; one
    /// that arrived moves its vehicle's heard bits forward and, if newer
    /// than what the coordinator has, becomes its vehicle's newest (fresh
    /// this tick).
    fn receive_reports(&mut self, t: f64, eps: f64) {
        self.fresh.iter_mut().for_each(|f| *f = false);
        let mut pending = std::mem::take(&mut self.to_coordinator);
        pending.retain(|(arrival, i, h, vouch, check)| {
            if *arrival > t + eps {
                return true;
            }
            if check.is_some_and(|(id, ri)| self.collided(id, ri)) {
                self.stats.collisions += 1;
                self.stats.reports_received -= 1;
                return false;
            }
            for &(j, alive_at) in vouch.iter() {
                self.vouched[j] = self.vouched[j].max(alive_at);
            }
            if self.heard[*i].is_none_or(|old| old.time <= h.time) {
                self.heard[*i] = Some(*h);
                self.fresh[*i] = true;
            }
            false
        });
        self.to_coordinator = pending;
    }

    /// The coordinator's report of each vehicle it has not lost at time
    /// `t`: its newest, propagated as a unicycle to `t` (as it stands with
    /// naive coordination), with the reading only when fresh this tick.
    fn newest_reports(&self, t: f64) -> Vec<Report> {
        let mut out = Vec::with_capacity(self.n);
        for i in 0..self.n {
            let Some(h) = self.heard[i] else { continue };
            // Silent: neither its own report nor another's heard bits
            // for three sends.
            if t - h.time.max(self.vouched[i]) > self.silence {
                continue;
            }
            let age = if self.naive { 0.0 } else { t - h.time };
            let (pos, theta) = propagate(h.pos, h.theta, h.v, h.omega, age);
            out.push(Report {
                id: i,
                pos,
                theta,
                measurement: if self.fresh[i] { h.measurement } else { None },
            });
        }
        out
    }

    /// Sends the reports `txs`: each that reaches the coordinator is put
    /// in flight to it, and to every vehicle that overhears it.
    fn deliver_reports(&mut self, txs: Vec<(usize, Heard, Vouch, Transmission)>) {
        for (i, h, vouch, tx) in txs {
            let id = self.remember(&tx);
            let fates = self.link.send(&tx);
            let d = fates[0];
            self.count(d);
            if let Delivery::Arrives(a) = d {
                self.stats.reports_received += 1;
                self.to_coordinator
                    .push((a, i, h, vouch, id.map(|id| (id, 0))));
            }
            for (ri, (&(node, _), fate)) in tx.receivers.iter().zip(&fates).enumerate().skip(1) {
                if let (Node::Vehicle(k), Delivery::Arrives(a)) = (node, *fate) {
                    self.to_listeners
                        .push((a, k, i, h.time, id.map(|id| (id, ri))));
                }
            }
        }
    }

    /// Vehicle `i`'s leader turn rate at time `t`, from the heading of its
    /// leader's velocity now and [`TURN_WINDOW`] ago (0 until the window is
    /// half full, for a leader at rest, or without a leader setpoint).
    fn leader_turn(&mut self, i: usize, t: f64, sp: Option<Setpoint>) -> f64 {
        let hist = &mut self.headings[i];
        let Some(Setpoint::Leader { velocity, .. }) = sp.filter(|_| !self.naive) else {
            hist.clear();
            return 0.0;
        };
        if velocity.norm() < 1e-9 {
            hist.clear();
            return 0.0;
        }
        let heading = velocity.y.atan2(velocity.x);
        hist.push_back((t, heading));
        while hist.len() > 2 && hist[1].0 <= t - TURN_WINDOW {
            hist.pop_front();
        }
        let (t0, h0) = hist[0];
        if t - t0 < 0.5 * TURN_WINDOW {
            return 0.0;
        }
        (wrap_angle(heading - h0) / (t - t0)).clamp(-TURN_MAX, TURN_MAX)
    }

    /// What each vehicle follows at tick `tick`, given the coordinator's
    /// setpoints of this tick (sent if the coordinator sends now).
    pub fn setpoints(
        &mut self,
        tick: u64,
        setpoints: &[(usize, Setpoint)],
        truth: &[Truth],
    ) -> Vec<Option<Setpoint>> {
        let t = tick as f64 * self.dt;
        let coord = self.coordinator_at(truth);
        let turns: Vec<f64> = (0..self.n)
            .map(|i| self.leader_turn(i, t, entry(setpoints, i)))
            .collect();
        self.hand_over(t, setpoints, truth, &turns);
        if self.sends_at(Node::Coordinator, tick) {
            self.broadcast(tick, t, coord, setpoints, truth, &turns);
        }
        let eps = 1e-9 * self.dt;
        (0..self.n).map(|i| self.followed(i, t, eps)).collect()
    }

    /// The coordinator's own vehicle gets its setpoint every tick (at time
    /// `t`, with its leader's turn rate from `turns`).
    fn hand_over(
        &mut self,
        t: f64,
        setpoints: &[(usize, Setpoint)],
        truth: &[Truth],
        turns: &[f64],
    ) {
        for (i, s) in truth.iter().enumerate() {
            if s.alive && self.link.colocated(Node::Vehicle(i), Node::Coordinator) {
                if let Some(sp) = entry(setpoints, i) {
                    self.to_vehicle[i].push((
                        t,
                        Held {
                            time: t,
                            setpoint: sp,
                            turn: turns[i],
                        },
                        None,
                    ));
                }
            }
        }
    }

    /// The coordinator's broadcast of tick `tick` (time `t`, from
    /// `coord`) to every live vehicle away from it: each entry that
    /// arrives is put in flight to its vehicle, with the leader's turn rate
    /// from `turns`.
    fn broadcast(
        &mut self,
        tick: u64,
        t: f64,
        coord: Vec2,
        setpoints: &[(usize, Setpoint)],
        truth: &[Truth],
        turns: &[f64],
    ) {
        self.stats.broadcasts += 1;
        let receivers: Vec<(Node, Vec2)> = (0..self.n)
            .filter(|&i| {
                truth[i].alive && !self.link.colocated(Node::Vehicle(i), Node::Coordinator)
            })
            .map(|i| (Node::Vehicle(i), truth[i].pos))
            .collect();
        let tx = Transmission {
            sender: Node::Coordinator,
            from: coord,
            time: t,
            seq: tick,
            message: Message::Setpoints { vehicles: self.n },
            receivers: receivers.clone(),
        };
        let id = self.remember(&tx);
        let fates = self.link.send(&tx);
        for (ri, ((node, _), d)) in receivers.into_iter().zip(fates).enumerate() {
            self.count(d);
            let Node::Vehicle(i) = node else { continue };
            if let (Delivery::Arrives(a), Some(sp)) = (d, entry(setpoints, i)) {
                self.stats.setpoints_received += 1;
                self.to_vehicle[i].push((
                    a,
                    Held {
                        time: t,
                        setpoint: sp,
                        turn: turns[i],
                    },
                    id.map(|id| (id, ri)),
                ));
            }
        }
    }

    /// What vehicle `i` follows at time `t`: the newest setpoint that has
    /// reached it by then (within `eps`; a collided one is taken back from
    /// the count), its leader point propagated from the broadcast's time
    /// (unless coordination is naive).
    fn followed(&mut self, i: usize, t: f64, eps: f64) -> Option<Setpoint> {
        let mut pending = std::mem::take(&mut self.to_vehicle[i]);
        pending.retain(|&(arrival, h, check)| {
            if arrival > t + eps {
                return true;
            }
            if check.is_some_and(|(id, ri)| self.collided(id, ri)) {
                self.stats.collisions += 1;
                self.stats.setpoints_received -= 1;
                return false;
            }
            if self.held[i].is_none_or(|old| old.time <= h.time) {
                self.held[i] = Some(h);
            }
            false
        });
        self.to_vehicle[i] = pending;
        let naive = self.naive;
        // The leader point goes on from the broadcast's time at
        // the leader's velocity, turning at its turn rate.
        self.held[i].map(|h| match h.setpoint {
            Setpoint::Leader { point, velocity } if !naive => {
                let speed = velocity.norm();
                let heading = velocity.y.atan2(velocity.x);
                let (point, heading) = propagate(point, heading, speed, h.turn, t - h.time);
                Setpoint::Leader {
                    point,
                    velocity: Vec2::new(heading.cos(), heading.sin()) * speed,
                }
            }
            other => other,
        })
    }
}

/// The coordinator's setpoint of vehicle `i` this tick, if it has one.
fn entry(setpoints: &[(usize, Setpoint)], i: usize) -> Option<Setpoint> {
    setpoints.iter().find(|s| s.0 == i).map(|s| s.1)
}

impl Links {
    /// One tick of `coord` behind the links: it steps on what has reached
    /// it by tick `tick` (given every vehicle's `truth` then), and each
    /// live vehicle gets the setpoint it holds (none before the first
    /// broadcast reaches it).
    pub fn step(
        &mut self,
        coord: &mut Coordinator,
        tick: u64,
        truth: &[Truth],
    ) -> (Vec<(usize, Setpoint)>, Status) {
        let reports = self.reports(tick, truth);
        let (setpoints, status) = coord.step(tick, &reports);
        let held = self.setpoints(tick, &setpoints, truth);
        let held = held
            .into_iter()
            .enumerate()
            .filter(|&(i, _)| truth[i].alive)
            .filter_map(|(i, h)| h.map(|sp| (i, sp)))
            .collect();
        (held, status)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn propagation_follows_the_unicycle() {
        let (p, th) = propagate(Vec2::zeros(), 0.0, 2.0, 0.0, 3.0);
        assert!((p - Vec2::new(6.0, 0.0)).norm() < 1e-12 && th == 0.0);
        // A quarter circle of radius 1.
        let w = 0.5;
        let (p, th) = propagate(Vec2::zeros(), 0.0, w, w, std::f64::consts::PI);
        assert!((p - Vec2::new(1.0, 1.0)).norm() < 1e-12, "{p:?}");
        assert!((th - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
