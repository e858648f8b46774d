//! `[comms]`: the links between the vehicles and the coordinator, and the
//! sizes of the packets they carry (which a TDMA slot must fit).

use super::error::{invalid, ScenarioError};
use crate::decimal::readable;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Size of a vehicle's report as the modem carries it, bits (the field
/// table is in docs/comms.md): id 6, flags 2, time stamp 16, x 20, y 20,
/// heading 10, speed 8, turn rate 8, reading 24, CRC 16.
pub const REPORT_BITS: u32 = 6 + 2 + 16 + 20 + 20 + 10 + 8 + 8 + 24 + 16;

/// Header of the coordinator's broadcast: time stamp 16, phase 2, count 6.
pub const SETPOINT_HEADER_BITS: u32 = 16 + 2 + 6;
/// One vehicle's entry of the broadcast: kind 2, point x/y 2 × 20,
/// velocity 2 × 12, turn rate 8.
pub const SETPOINT_ENTRY_BITS: u32 = 2 + 20 + 20 + 12 + 12 + 8;
/// The broadcast's CRC.
pub const CRC_BITS: u32 = 16;

/// Size of the coordinator's setpoint broadcast to `vehicles` vehicles, bits.
pub const fn setpoint_bits(vehicles: usize) -> u32 {
    SETPOINT_HEADER_BITS + SETPOINT_ENTRY_BITS * vehicles as u32 + CRC_BITS
}

/// Which link model carries reports and setpoints (docs/comms.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkModelKind {
    /// Every message arrives at once, never lost (the default).
    Ideal,
    /// Acoustic modems: sound speed, packet time, TDMA or ALOHA, range, loss.
    Acoustic,
}

/// Medium access of the acoustic model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Access {
    /// Fixed slots in `order`, one per sender, repeated every cycle.
    Tdma,
    /// No schedule: each sender picks a random time in every
    /// `aloha_interval`; packets overlapping at a receiver collide.
    Aloha,
}

/// How the coordinator and the vehicles use what the acoustic links bring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coordination {
    /// The coordinator propagates each vehicle from its newest report's
    /// time stamp, and each vehicle its leader point from the broadcast's
    /// (the default).
    DelayAware,
    /// Both use the newest message as it stands: a vehicle is where it last
    /// said it was, a leader point stays where it was sent (for comparison).
    Naive,
}

/// How the loss probability rises from `loss_p0` at range 0 to `loss_max`
/// at `max_range`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossCurve {
    Linear,
    /// A logistic step at `loss_midpoint · max_range`, `loss_width ·
    /// max_range` wide, rescaled to pass through both end points.
    Logistic,
}

/// The `[comms]` section (docs/comms.md). Only `model = "acoustic"` reads
/// the other keys; their ranges are checked whatever the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    pub model: LinkModelKind,
    /// Seed of every loss and access draw; absent = the scenario's seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Speed of sound, m/s.
    pub sound_speed: f64,
    /// Modem bit rate, bit/s: a packet lasts `packet_overhead + bits /
    /// bit_rate` (sizes in docs/comms.md).
    pub bit_rate: f64,
    /// Fixed part of every packet's duration (acquisition, header), s.
    pub packet_overhead: f64,
    /// Duration of every packet, s, instead of the bit-rate rule.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub packet_duration: Option<f64>,
    /// `tdma` (default) or `aloha`.
    pub access: Access,
    /// TDMA slot length, s; a packet and its flight over `max_range` must
    /// fit in one.
    pub slot: f64,
    /// TDMA slot owners in order, `"coordinator"` and `"vehicle-K"`, each
    /// once; absent = the coordinator, then every vehicle by id (the
    /// coordinator's own vehicle has no slot of its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<Vec<String>>,
    /// ALOHA: each sender sends once in every interval of this length, s.
    pub aloha_interval: f64,
    /// Beyond this distance nothing is received, m.
    pub max_range: f64,
    /// Loss probability at range 0 and at `max_range`, in [0, 1].
    pub loss_p0: f64,
    pub loss_max: f64,
    pub loss_curve: LossCurve,
    /// Logistic curve: midpoint and width as fractions of `max_range`.
    pub loss_midpoint: f64,
    pub loss_width: f64,
    /// Where the coordinator runs: `"gateway"` (a fixed surface node at
    /// `gateway`) or `"vehicle-K"` (on vehicle K: its own reports and
    /// setpoints need no modem).
    pub coordinator: String,
    /// Position of the gateway, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gateway: Option<[f64; 2]>,
    /// `delay-aware` (default) or `naive`.
    pub coordination: Coordination,
}

impl Default for CommsConfig {
    fn default() -> Self {
        CommsConfig {
            model: LinkModelKind::Ideal,
            seed: None,
            sound_speed: 1500.0,
            bit_rate: 2400.0,
            packet_overhead: 0.05,
            packet_duration: None,
            access: Access::Tdma,
            slot: 1.0,
            order: None,
            aloha_interval: 6.0,
            max_range: 1000.0,
            loss_p0: 0.0,
            loss_max: 0.2,
            loss_curve: LossCurve::Linear,
            loss_midpoint: 0.7,
            loss_width: 0.1,
            coordinator: "gateway".into(),
            gateway: None,
            coordination: Coordination::DelayAware,
        }
    }
}

/// A node of the acoustic network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Node {
    Coordinator,
    Vehicle(usize),
}

impl Node {
    /// `"coordinator"` or `"vehicle-K"`.
    pub fn parse(s: &str) -> Option<Node> {
        if s == "coordinator" {
            return Some(Node::Coordinator);
        }
        let k = s.strip_prefix("vehicle-")?;
        if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) || k.len() > 4 {
            return None;
        }
        k.parse().ok().map(Node::Vehicle)
    }
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Node::Coordinator => write!(f, "coordinator"),
            Node::Vehicle(k) => write!(f, "vehicle-{k}"),
        }
    }
}

impl CommsConfig {
    pub fn is_default(&self) -> bool {
        *self == CommsConfig::default()
    }

    /// The vehicle the coordinator runs on, or `None` for the gateway.
    /// Call on a validated scenario.
    pub fn host(&self) -> Option<usize> {
        match Node::parse(&self.coordinator) {
            Some(Node::Vehicle(k)) => Some(k),
            _ => None,
        }
    }

    /// The TDMA order as nodes (validated scenarios only).
    pub fn slot_order(&self, vehicles: usize) -> Vec<Node> {
        match &self.order {
            Some(o) => o.iter().filter_map(|s| Node::parse(s)).collect(),
            None => {
                let host = self.host();
                std::iter::once(Node::Coordinator)
                    .chain(
                        (0..vehicles)
                            .filter(|&k| Some(k) != host)
                            .map(Node::Vehicle),
                    )
                    .collect()
            }
        }
    }
}

impl CommsConfig {
    /// `vehicles` is the fleet's size (the nodes that exist).
    pub(super) fn validate(&self, vehicles: usize) -> Result<(), ScenarioError> {
        let c = self;
        let positive: [(&str, f64); 6] = [
            ("comms.sound_speed", c.sound_speed),
            ("comms.bit_rate", c.bit_rate),
            ("comms.slot", c.slot),
            ("comms.aloha_interval", c.aloha_interval),
            ("comms.max_range", c.max_range),
            ("comms.loss_width", c.loss_width),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    key,
                    format!("must be a finite number > 0, got {}", readable(v)),
                ));
            }
        }
        if !(c.packet_overhead.is_finite() && c.packet_overhead >= 0.0) {
            return Err(invalid(
                "comms.packet_overhead",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    readable(c.packet_overhead)
                ),
            ));
        }
        if let Some(d) = c.packet_duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(
                    "comms.packet_duration",
                    format!("must be a finite number > 0, got {}", readable(d)),
                ));
            }
        }
        for (key, p) in [("comms.loss_p0", c.loss_p0), ("comms.loss_max", c.loss_max)] {
            if !(0.0..=1.0).contains(&p) {
                return Err(invalid(
                    key,
                    format!("must be in [0, 1], got {}", readable(p)),
                ));
            }
        }
        if c.loss_max < c.loss_p0 {
            return Err(invalid(
                "comms.loss_max",
                format!(
                    "must be ≥ comms.loss_p0 = {} (loss rises with range), got {}",
                    readable(c.loss_p0),
                    readable(c.loss_max)
                ),
            ));
        }
        if !(c.loss_midpoint > 0.0 && c.loss_midpoint < 1.0) {
            return Err(invalid(
                "comms.loss_midpoint",
                format!(
                    "must be in (0, 1) (a fraction of max_range), got {}",
                    readable(c.loss_midpoint)
                ),
            ));
        }
        if let Some([x, y]) = c.gateway {
            if !(x.is_finite() && y.is_finite()) {
                return Err(invalid(
                    "comms.gateway",
                    "must be two finite numbers [x, y]",
                ));
            }
        }
        self.validate_site(vehicles)?;
        self.validate_order(vehicles)?;
        self.validate_acoustic(vehicles)
    }

    /// Where the coordinator runs: the gateway or an existing vehicle.
    fn validate_site(&self, n: usize) -> Result<(), ScenarioError> {
        let c = self;
        let site = Node::parse(&c.coordinator);
        match site {
            Some(Node::Coordinator) | None => {
                if c.coordinator != "gateway" {
                    return Err(invalid(
                        "comms.coordinator",
                        format!(
                            "must be \"gateway\" or \"vehicle-K\" with K < {n}, got {:?}",
                            c.coordinator
                        ),
                    ));
                }
            }
            Some(Node::Vehicle(k)) if k >= n => {
                return Err(invalid(
                    "comms.coordinator",
                    format!("vehicle-{k} does not exist (vehicles = {n})"),
                ));
            }
            Some(Node::Vehicle(_)) => {}
        }
        Ok(())
    }

    /// The TDMA order: every node that sends, once.
    fn validate_order(&self, n: usize) -> Result<(), ScenarioError> {
        let c = self;
        let host = c.host();
        if let Some(order) = &c.order {
            let mut seen = std::collections::BTreeSet::new();
            for s in order {
                let node = match Node::parse(s) {
                    Some(Node::Vehicle(k)) if k >= n => {
                        return Err(invalid(
                            "comms.order",
                            format!("{s} does not exist (vehicles = {n})"),
                        ))
                    }
                    Some(node) => node,
                    None => {
                        return Err(invalid(
                            "comms.order",
                            format!("{s:?} is neither \"coordinator\" nor \"vehicle-K\""),
                        ))
                    }
                };
                if let (Node::Vehicle(k), Some(h)) = (node, host) {
                    if k == h {
                        return Err(invalid(
                            "comms.order",
                            format!(
                                "{s} carries the coordinator: its slot is the \"coordinator\" slot"
                            ),
                        ));
                    }
                }
                if !seen.insert(node) {
                    return Err(invalid("comms.order", format!("{s} appears twice")));
                }
            }
            for node in std::iter::once(Node::Coordinator)
                .chain((0..n).filter(|&k| Some(k) != host).map(Node::Vehicle))
            {
                if !seen.contains(&node) {
                    return Err(invalid("comms.order", format!("{node} has no slot")));
                }
            }
        }
        Ok(())
    }

    /// What the acoustic model needs: the gateway's position, and slots
    /// long enough for each packet and its flight.
    fn validate_acoustic(&self, n: usize) -> Result<(), ScenarioError> {
        let c = self;
        let host = c.host();
        if c.model == LinkModelKind::Acoustic {
            if host.is_none() && c.gateway.is_none() {
                return Err(invalid(
                    "comms.gateway",
                    "the acoustic model with coordinator = \"gateway\" needs the gateway's position [x, y]",
                ));
            }
            if c.access == Access::Tdma {
                let guard = c.max_range / c.sound_speed;
                for node in c.slot_order(n) {
                    let bits = match node {
                        Node::Coordinator => setpoint_bits(n),
                        Node::Vehicle(_) => REPORT_BITS,
                    };
                    let packet = c
                        .packet_duration
                        .unwrap_or(c.packet_overhead + bits as f64 / c.bit_rate);
                    if packet + guard > c.slot {
                        return Err(invalid(
                            "comms.slot",
                            format!(
                                "{} s is too short for the {node}'s packet ({packet:.3} s) and its \
                                 flight over max_range ({guard:.3} s)",
                                c.slot
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}
