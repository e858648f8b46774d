//! The link model between vehicles and coordinator (docs/comms.md): given
//! one message send (who, from where, when, to whom), when does it arrive at
//! each receiver, or why is it dropped.
//!
//! `ideal` (the default) delivers everything at once. `acoustic` models an
//! underwater modem: a packet lasts `packet_overhead + bits / bit_rate` (or
//! a fixed `packet_duration`) and arrives, fully decoded, `range / c` after
//! its end; nothing is heard beyond `max_range`; each receiver loses a packet
//! independently with a probability rising with range; senders take turns in
//! a TDMA cycle, or send at random times (ALOHA) and collide.
//!
//! Every draw is a pure function of `(seed, sender, receiver, seq)`, `seq`
//! being the caller's number of the send (its tick), not of a generator's
//! state: any two loops that make the same sends see the same losses,
//! whatever order they ask in.
//!
//! Units: metres, seconds.

use crate::rng::Rng;
use crate::scenario::{Access, CommsConfig, LinkModelKind, LossCurve, Scenario};
use crate::Vec2;

pub use crate::scenario::{
    setpoint_bits, Node, CRC_BITS, REPORT_BITS, SETPOINT_ENTRY_BITS, SETPOINT_HEADER_BITS,
};

/// What a packet carries (it sets the packet's size).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// One vehicle's report ([`REPORT_BITS`]) and its heard bits, one per
    /// vehicle of the fleet.
    Report { vehicles: usize },
    /// The coordinator's broadcast with one entry per vehicle
    /// ([`setpoint_bits`]).
    Setpoints { vehicles: usize },
}

impl Message {
    pub fn bits(self) -> u32 {
        match self {
            Message::Report { vehicles } => REPORT_BITS + vehicles as u32,
            Message::Setpoints { vehicles } => setpoint_bits(vehicles),
        }
    }
}

/// Why a receiver does not get a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    /// Farther than `max_range` from the sender.
    OutOfRange,
    /// Lost by the range-dependent loss draw.
    Lost,
    /// Overlapped at the receiver by another packet (ALOHA), or arrived
    /// while the receiver was itself sending (half duplex).
    Collision,
}

/// The fate of one packet at one receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delivery {
    /// Decoded at this time, s.
    Arrives(f64),
    Dropped(Drop),
}

impl Delivery {
    pub fn arrival(self) -> Option<f64> {
        match self {
            Delivery::Arrives(t) => Some(t),
            Delivery::Dropped(_) => None,
        }
    }
}

/// One send: `sender` at `from` starts sending `message` at `time`. `seq`
/// numbers the sender's sends (the send tick is a good one); it keys the
/// loss draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Transmission {
    pub sender: Node,
    pub from: Vec2,
    pub time: f64,
    pub seq: u64,
    pub message: Message,
    /// Every receiver and its position at the send time.
    pub receivers: Vec<(Node, Vec2)>,
}

/// RNG stream of loss draws ("loss").
const LOSS_STREAM: u64 = 0x6c6f_7373;
/// RNG stream of ALOHA send times ("aloha").
const ALOHA_STREAM: u64 = 0x0061_6c6f_6861;

fn node_code(n: Node) -> u64 {
    match n {
        Node::Coordinator => u64::MAX,
        Node::Vehicle(k) => k as u64,
    }
}

/// The resolved link model of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub model: LinkModelKind,
    pub seed: u64,
    pub sound_speed: f64,
    pub bit_rate: f64,
    pub packet_overhead: f64,
    pub packet_duration: Option<f64>,
    pub access: Access,
    pub slot: f64,
    /// TDMA slot owners, in order.
    pub order: Vec<Node>,
    pub aloha_interval: f64,
    pub max_range: f64,
    pub loss_p0: f64,
    pub loss_max: f64,
    pub loss_curve: LossCurve,
    pub loss_midpoint: f64,
    pub loss_width: f64,
    /// The vehicle carrying the coordinator, or `None` for the gateway.
    pub host: Option<usize>,
    pub gateway: Option<Vec2>,
}

impl Link {
    /// The link model of a validated scenario.
    pub fn new(sc: &Scenario) -> Link {
        Link::from_config(&sc.comms, sc.vehicles, sc.seed)
    }

    /// The link model of a validated `[comms]` section for `vehicles`
    /// vehicles; `seed` is used unless the section sets its own.
    pub fn from_config(c: &CommsConfig, vehicles: usize, seed: u64) -> Link {
        Link {
            model: c.model,
            seed: c.seed.unwrap_or(seed),
            sound_speed: c.sound_speed,
            bit_rate: c.bit_rate,
            packet_overhead: c.packet_overhead,
            packet_duration: c.packet_duration,
            access: c.access,
            slot: c.slot,
            order: c.slot_order(vehicles),
            aloha_interval: c.aloha_interval,
            max_range: c.max_range,
            loss_p0: c.loss_p0,
            loss_max: c.loss_max,
            loss_curve: c.loss_curve,
            loss_midpoint: c.loss_midpoint,
            loss_width: c.loss_width,
            host: c.host(),
            gateway: c.gateway.map(|[x, y]| Vec2::new(x, y)),
        }
    }

    pub fn is_ideal(&self) -> bool {
        self.model == LinkModelKind::Ideal
    }

    /// Where the coordinator is, given every vehicle's position.
    pub fn coordinator_position(&self, vehicles: &[Vec2]) -> Option<Vec2> {
        match self.host {
            Some(k) => vehicles.get(k).copied(),
            None => self.gateway,
        }
    }

    /// Whether `a` and `b` sit on the same platform (the coordinator and
    /// its host vehicle): their messages need no modem.
    pub fn colocated(&self, a: Node, b: Node) -> bool {
        let on_host = |n: Node| match n {
            Node::Coordinator => true,
            Node::Vehicle(k) => Some(k) == self.host,
        };
        a == b || (self.host.is_some() && on_host(a) && on_host(b))
    }

    /// How long the modem takes to send `message`, s.
    pub fn packet_time(&self, message: Message) -> f64 {
        self.packet_duration
            .unwrap_or(self.packet_overhead + message.bits() as f64 / self.bit_rate)
    }

    /// From the start of sending to decoding at distance `range`:
    /// the packet's duration plus its flight, s.
    pub fn delay(&self, message: Message, range: f64) -> f64 {
        self.packet_time(message) + range / self.sound_speed
    }

    /// Probability that a packet sent over `range` is lost (within
    /// `max_range`; beyond it nothing arrives).
    pub fn loss_probability(&self, range: f64) -> f64 {
        let x = (range / self.max_range).clamp(0.0, 1.0);
        let s = match self.loss_curve {
            LossCurve::Linear => x,
            LossCurve::Logistic => {
                let f = |u: f64| 1.0 / (1.0 + (-(u - self.loss_midpoint) / self.loss_width).exp());
                let (lo, hi) = (f(0.0), f(1.0));
                ((f(x) - lo) / (hi - lo)).clamp(0.0, 1.0)
            }
        };
        self.loss_p0 + (self.loss_max - self.loss_p0) * s
    }

    /// The uniform draw in [0, 1) that decides whether `sender`'s send
    /// `seq` is lost at `receiver`.
    pub fn loss_draw(&self, sender: Node, receiver: Node, seq: u64) -> f64 {
        Rng::keyed(
            self.seed,
            &[LOSS_STREAM, node_code(sender), node_code(receiver), seq],
        )
        .uniform()
    }

    /// The fate of `tx` at each of its receivers, in their order, leaving
    /// collisions aside (see [`Link::resolve`]).
    pub fn send(&self, tx: &Transmission) -> Vec<Delivery> {
        tx.receivers
            .iter()
            .map(|&(r, pos)| self.deliver_one(tx, r, pos))
            .collect()
    }

    fn deliver_one(&self, tx: &Transmission, r: Node, pos: Vec2) -> Delivery {
        if self.is_ideal() || self.colocated(tx.sender, r) {
            return Delivery::Arrives(tx.time);
        }
        let d = (pos - tx.from).norm();
        if d > self.max_range {
            return Delivery::Dropped(Drop::OutOfRange);
        }
        if self.loss_draw(tx.sender, r, tx.seq) < self.loss_probability(d) {
            return Delivery::Dropped(Drop::Lost);
        }
        Delivery::Arrives(tx.time + self.delay(tx.message, d))
    }

    /// The fate of every send of a batch at each of its receivers, with
    /// collisions: a packet is dropped at a receiver if any other packet
    /// from within `max_range` overlaps it there, or if the receiver sends
    /// while it arrives (modems are half duplex). Packets between
    /// co-located nodes never collide. The batch must hold every send that
    /// could overlap (a window longer than a packet and its flight).
    pub fn resolve(&self, txs: &[Transmission]) -> Vec<Vec<Delivery>> {
        let mut out: Vec<Vec<Delivery>> = txs.iter().map(|tx| self.send(tx)).collect();
        if self.is_ideal() {
            return out;
        }
        for (i, tx) in txs.iter().enumerate() {
            for (j, &(r, pos)) in tx.receivers.iter().enumerate() {
                if self.colocated(tx.sender, r) {
                    continue;
                }
                // Every receiver hears the packet (or its interference)
                // over its whole length, decoded or not.
                let d = (pos - tx.from).norm();
                if d > self.max_range {
                    continue;
                }
                let start = tx.time + d / self.sound_speed;
                let end = start + self.packet_time(tx.message);
                let clash = txs.iter().enumerate().any(|(k, other)| {
                    if k == i {
                        return false;
                    }
                    let dur = self.packet_time(other.message);
                    if self.colocated(other.sender, r) {
                        // The receiver (or its platform) is sending.
                        return other.time < end && other.time + dur > start;
                    }
                    let e = (pos - other.from).norm();
                    if e > self.max_range {
                        return false;
                    }
                    let s2 = other.time + e / self.sound_speed;
                    s2 < end && s2 + dur > start
                });
                if clash {
                    out[i][j] = Delivery::Dropped(Drop::Collision);
                }
            }
        }
        out
    }

    /// Length of one TDMA cycle, s.
    pub fn cycle(&self) -> f64 {
        self.slot * self.order.len() as f64
    }

    /// The TDMA slot owner at time `t` (slots count from t = 0).
    pub fn slot_owner(&self, t: f64) -> Option<Node> {
        if self.order.is_empty() || t < 0.0 {
            return None;
        }
        let k = (t / self.slot).floor() as u64;
        Some(self.order[(k % self.order.len() as u64) as usize])
    }

    /// The earliest time ≥ `t` at which `sender` may start sending: `t`
    /// itself for the ideal model; the start of its next TDMA slot; or its
    /// ALOHA send time in the current interval (the next one if that has
    /// passed). `None` if the sender has no slot.
    pub fn next_slot(&self, sender: Node, t: f64) -> Option<f64> {
        if self.is_ideal() {
            return Some(t);
        }
        // Slack for times computed as tick · dt.
        let eps = 1e-9 * self.slot.max(self.aloha_interval);
        match self.access {
            Access::Tdma => {
                let i = self.order.iter().position(|&n| n == sender)? as f64;
                let n = self.order.len() as f64;
                let cycle = self.cycle();
                let k = ((t - i * self.slot - eps) / cycle).ceil().max(0.0);
                Some((k * n + i) * self.slot)
            }
            Access::Aloha => {
                let w = self.aloha_interval;
                let mut k = ((t / w).floor()).max(0.0) as u64;
                loop {
                    let s = self.aloha_time(sender, k);
                    if s >= t - eps {
                        return Some(s);
                    }
                    k += 1;
                }
            }
        }
    }

    /// `sender`'s random send time in ALOHA interval `k`.
    pub fn aloha_time(&self, sender: Node, k: u64) -> f64 {
        let u = Rng::keyed(self.seed, &[ALOHA_STREAM, node_code(sender), k]).uniform();
        (k as f64 + u) * self.aloha_interval
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::v2;

    fn acoustic(text: &str) -> Link {
        let sc = Scenario::from_toml(&format!(
            "[comms]\nmodel = \"acoustic\"\ngateway = [0.0, 0.0]\n{text}"
        ))
        .unwrap();
        Link::new(&sc)
    }

    fn tx(sender: Node, seq: u64, time: f64, receivers: &[(Node, Vec2)]) -> Transmission {
        Transmission {
            sender,
            from: v2(0.0, 0.0),
            time,
            seq,
            message: Message::Report { vehicles: 0 },
            receivers: receivers.to_vec(),
        }
    }

    /// |k - n p| within `z` binomial standard deviations.
    fn within_binomial(k: u64, n: u64, p: f64, z: f64) -> bool {
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        (k as f64 - n as f64 * p).abs() <= z * sd.max(0.5)
    }

    #[test]
    fn message_sizes() {
        assert_eq!(REPORT_BITS, 130);
        assert_eq!(Message::Report { vehicles: 5 }.bits(), 135);
        assert_eq!(setpoint_bits(5), 24 + 5 * 74 + 16);
        assert_eq!(Message::Setpoints { vehicles: 5 }.bits(), 410);
    }

    #[test]
    fn ideal_delivers_everything_at_once() {
        let link = Link::new(&Scenario::default());
        assert!(link.is_ideal());
        let far = v2(1e6, 0.0);
        let t = tx(Node::Vehicle(1), 3, 12.5, &[(Node::Coordinator, far)]);
        assert_eq!(link.send(&t), vec![Delivery::Arrives(12.5)]);
        assert_eq!(link.next_slot(Node::Vehicle(1), 12.5), Some(12.5));
        assert_eq!(link.resolve(&[t.clone(), t]).len(), 2);
    }

    #[test]
    fn delay_is_packet_time_plus_flight() {
        let link =
            acoustic("loss_max = 0.0\nbit_rate = 1300.0\npacket_overhead = 0.2\nslot = 2.0\n");
        let packet = 0.2 + 130.0 / 1300.0;
        assert!((link.packet_time(Message::Report { vehicles: 0 }) - packet).abs() < 1e-12);
        for d in [0.0, 1.0, 450.0, 999.0] {
            let t = tx(
                Node::Vehicle(0),
                1,
                10.0,
                &[(Node::Coordinator, v2(0.0, d))],
            );
            let a = link.send(&t)[0].arrival().unwrap();
            assert!((a - (10.0 + packet + d / 1500.0)).abs() < 1e-12, "{d}: {a}");
        }
        let fixed =
            acoustic("loss_max = 0.0\npacket_duration = 0.5\nsound_speed = 1480.0\nslot = 2.0\n");
        let t = tx(
            Node::Coordinator,
            1,
            0.0,
            &[(Node::Vehicle(2), v2(296.0, 0.0))],
        );
        let a = fixed.send(&t)[0].arrival().unwrap();
        assert!((a - (0.5 + 0.2)).abs() < 1e-12, "{a}");
    }

    #[test]
    fn range_cut_off() {
        let link = acoustic("loss_max = 0.0\nmax_range = 800.0\n");
        let rs = [
            (Node::Vehicle(0), v2(799.9, 0.0)),
            (Node::Vehicle(1), v2(0.0, 800.1)),
            (Node::Vehicle(2), v2(5000.0, 0.0)),
        ];
        let out = link.send(&tx(Node::Coordinator, 0, 0.0, &rs));
        assert!(out[0].arrival().is_some());
        assert_eq!(out[1], Delivery::Dropped(Drop::OutOfRange));
        assert_eq!(out[2], Delivery::Dropped(Drop::OutOfRange));
    }

    #[test]
    fn tdma_schedule() {
        // Gateway coordinator, 5 vehicles: 6 slots of 1 s.
        let link = acoustic("slot = 1.0\n");
        assert_eq!(link.order.len(), 6);
        assert_eq!(link.cycle(), 6.0);
        assert_eq!(link.order[0], Node::Coordinator);
        assert_eq!(link.slot_owner(0.5), Some(Node::Coordinator));
        assert_eq!(link.slot_owner(3.2), Some(Node::Vehicle(2)));
        assert_eq!(link.slot_owner(9.99), Some(Node::Vehicle(2)));
        assert_eq!(link.next_slot(Node::Coordinator, 0.0), Some(0.0));
        assert_eq!(link.next_slot(Node::Coordinator, 0.1), Some(6.0));
        assert_eq!(link.next_slot(Node::Vehicle(0), 0.0), Some(1.0));
        assert_eq!(link.next_slot(Node::Vehicle(4), 5.0), Some(5.0));
        assert_eq!(link.next_slot(Node::Vehicle(4), 5.0 + 1e-6), Some(11.0));
        // A time computed as tick · dt a hair past the slot start still
        // counts as the slot start.
        assert_eq!(link.next_slot(Node::Vehicle(1), 0.1 * 20.0), Some(2.0));
        assert_eq!(link.next_slot(Node::Vehicle(9), 0.0), None);
        // Every sender's slots are exactly one cycle apart and owned by it.
        for node in link.order.clone() {
            let mut t = 0.0;
            let mut prev: Option<f64> = None;
            for _ in 0..50 {
                let s = link.next_slot(node, t).unwrap();
                assert_eq!(link.slot_owner(s + 0.5), Some(node));
                if let Some(p) = prev {
                    assert!((s - p - 6.0).abs() < 1e-9);
                }
                prev = Some(s);
                t = s + 0.01;
            }
        }
        // An explicit order, coordinator on vehicle 0 (no slot of its own).
        let own = acoustic(
            "coordinator = \"vehicle-0\"\norder = [\"vehicle-3\", \"coordinator\", \"vehicle-1\", \
             \"vehicle-2\", \"vehicle-4\"]\nslot = 2.0\n",
        );
        assert_eq!(own.cycle(), 10.0);
        assert_eq!(own.next_slot(Node::Coordinator, 0.5), Some(2.0));
        assert_eq!(own.next_slot(Node::Vehicle(3), 0.5), Some(10.0));
        assert_eq!(own.next_slot(Node::Vehicle(0), 0.5), None);
    }

    #[test]
    fn coordinator_on_a_vehicle_talks_to_it_without_a_modem() {
        let link = acoustic("coordinator = \"vehicle-0\"\nloss_p0 = 1.0\nloss_max = 1.0\n");
        let rs = [
            (Node::Vehicle(0), v2(0.0, 0.0)),
            (Node::Vehicle(1), v2(10.0, 0.0)),
        ];
        let out = link.send(&tx(Node::Coordinator, 0, 4.0, &rs));
        assert_eq!(
            out,
            vec![Delivery::Arrives(4.0), Delivery::Dropped(Drop::Lost)]
        );
        let pos = [v2(7.0, 1.0), v2(0.0, 0.0)];
        assert_eq!(link.coordinator_position(&pos), Some(v2(7.0, 1.0)));
    }

    #[test]
    fn loss_curve_rises_from_p0_to_p_max() {
        for curve in ["linear", "logistic"] {
            let link = acoustic(&format!(
                "loss_p0 = 0.05\nloss_max = 0.6\nloss_curve = \"{curve}\"\n"
            ));
            assert!((link.loss_probability(0.0) - 0.05).abs() < 1e-12);
            assert!((link.loss_probability(1000.0) - 0.6).abs() < 1e-12);
            let mut prev = 0.0;
            for k in 0..=100 {
                let p = link.loss_probability(k as f64 * 10.0);
                assert!(p >= prev - 1e-15, "{curve} falls at {k}");
                prev = p;
            }
        }
        let lin = acoustic("loss_p0 = 0.1\nloss_max = 0.5\n");
        assert!((lin.loss_probability(500.0) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn loss_rate_within_binomial_bounds() {
        let n = 100_000u64;
        for (p0, pmax, d) in [(0.1, 0.1, 10.0), (0.0, 0.5, 600.0), (0.3, 0.3, 999.0)] {
            let link = acoustic(&format!("loss_p0 = {p0}\nloss_max = {pmax}\n"));
            let p = link.loss_probability(d);
            let lost = (0..n)
                .filter(|&seq| {
                    let t = tx(
                        Node::Vehicle(2),
                        seq,
                        0.0,
                        &[(Node::Coordinator, v2(d, 0.0))],
                    );
                    link.send(&t)[0] == Delivery::Dropped(Drop::Lost)
                })
                .count() as u64;
            assert!(
                within_binomial(lost, n, p, 4.5),
                "p = {p}: {lost} of {n} lost"
            );
        }
    }

    #[test]
    fn broadcast_losses_are_independent_across_receivers() {
        let n = 100_000u64;
        let link = acoustic("loss_p0 = 0.3\nloss_max = 0.3\n");
        let rs = [
            (Node::Vehicle(0), v2(100.0, 0.0)),
            (Node::Vehicle(1), v2(0.0, 100.0)),
        ];
        let (mut a, mut b, mut both) = (0, 0, 0);
        for seq in 0..n {
            let out = link.send(&tx(Node::Coordinator, seq, 0.0, &rs));
            let la = out[0].arrival().is_none();
            let lb = out[1].arrival().is_none();
            a += la as u64;
            b += lb as u64;
            both += (la && lb) as u64;
        }
        assert!(within_binomial(a, n, 0.3, 4.5), "{a}");
        assert!(within_binomial(b, n, 0.3, 4.5), "{b}");
        assert!(within_binomial(both, n, 0.09, 4.5), "{both}");
    }

    #[test]
    fn draws_are_deterministic_per_seed_and_order_free() {
        let a = acoustic("loss_p0 = 0.5\nloss_max = 0.5\naccess = \"aloha\"\n");
        let b = acoustic("loss_p0 = 0.5\nloss_max = 0.5\naccess = \"aloha\"\n");
        let c = acoustic("loss_p0 = 0.5\nloss_max = 0.5\naccess = \"aloha\"\nseed = 99\n");
        let rs = [(Node::Coordinator, v2(50.0, 0.0))];
        let fates = |l: &Link, seqs: &mut dyn Iterator<Item = u64>| {
            let mut v: Vec<(u64, Delivery)> = seqs
                .map(|s| (s, l.send(&tx(Node::Vehicle(1), s, 0.0, &rs))[0]))
                .collect();
            v.sort_by_key(|x| x.0);
            v
        };
        let fa = fates(&a, &mut (0..1000));
        assert_eq!(fa, fates(&b, &mut (0..1000).rev()));
        assert_ne!(fa, fates(&c, &mut (0..1000)));
        let times = |l: &Link| {
            (0..100)
                .map(|k| l.aloha_time(Node::Vehicle(3), k))
                .collect::<Vec<_>>()
        };
        assert_eq!(times(&a), times(&b));
        assert_ne!(times(&a), times(&c));
    }

    #[test]
    fn aloha_send_times_fall_once_in_each_interval() {
        let link = acoustic("access = \"aloha\"\naloha_interval = 4.0\n");
        let mut t = 0.0;
        for k in 0..200u64 {
            let s = link.next_slot(Node::Vehicle(1), t).unwrap();
            assert!(
                s >= t && s >= k as f64 * 4.0 && s < (k + 1) as f64 * 4.0,
                "{k}: {s}"
            );
            t = (k + 1) as f64 * 4.0;
        }
    }

    #[test]
    fn overlapping_aloha_packets_collide() {
        let link = acoustic("access = \"aloha\"\nloss_max = 0.0\npacket_duration = 1.0\n");
        let coord = (Node::Coordinator, v2(0.0, 0.0));
        let mut a = tx(Node::Vehicle(0), 0, 10.0, &[coord]);
        a.from = v2(300.0, 0.0); // arrives 10.2 .. 11.2
        let mut b = tx(Node::Vehicle(1), 0, 10.5, &[coord]);
        b.from = v2(0.0, 600.0); // 10.9 .. 11.9
        let mut c = tx(Node::Vehicle(2), 0, 12.0, &[coord]);
        c.from = v2(0.0, 150.0); // 12.1 .. 13.1: clear
        let out = link.resolve(&[a.clone(), b.clone(), c.clone()]);
        assert_eq!(out[0][0], Delivery::Dropped(Drop::Collision));
        assert_eq!(out[1][0], Delivery::Dropped(Drop::Collision));
        assert!(out[2][0].arrival().is_some());
        // A sender out of range of the receiver does not interfere there.
        b.from = v2(0.0, 1500.0);
        let out = link.resolve(&[a.clone(), b]);
        assert!(out[0][0].arrival().is_some());
        // Half duplex: the coordinator sending while a arrives loses a.
        let mut d = tx(
            Node::Coordinator,
            0,
            10.8,
            &[(Node::Vehicle(3), v2(10.0, 0.0))],
        );
        d.message = Message::Setpoints { vehicles: 5 };
        let out = link.resolve(&[a, d]);
        assert_eq!(out[0][0], Delivery::Dropped(Drop::Collision));
    }

    #[test]
    fn tdma_packets_never_collide() {
        // Slots fit a packet and its flight over max_range, so a batch of
        // sends at every owner's slot start is collision-free.
        let link = acoustic("loss_max = 0.0\n");
        let pos = |k: usize| v2(300.0 * (k as f64).cos(), 300.0 * (k as f64).sin());
        let mut txs = vec![];
        for (seq, t) in (0..3).map(|c| c as f64 * link.cycle()).enumerate() {
            for node in link.order.clone() {
                let time = link.next_slot(node, t).unwrap();
                let (from, message, receivers) = match node {
                    Node::Coordinator => (
                        v2(0.0, 0.0),
                        Message::Setpoints { vehicles: 5 },
                        (0..5).map(|k| (Node::Vehicle(k), pos(k))).collect(),
                    ),
                    Node::Vehicle(k) => (
                        pos(k),
                        Message::Report { vehicles: 0 },
                        vec![(Node::Coordinator, v2(0.0, 0.0))],
                    ),
                };
                txs.push(Transmission {
                    sender: node,
                    from,
                    time,
                    seq: seq as u64,
                    message,
                    receivers,
                });
            }
        }
        for out in link.resolve(&txs) {
            assert!(out.iter().all(|d| d.arrival().is_some()), "{out:?}");
        }
    }
}
