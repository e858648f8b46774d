//! Faults: who they are aimed at, what they do, when, and how `P@T` is
//! read from the command line.

use crate::options::UsageError;
use fleet_common::scenario::Scenario;

/// Who a fault is aimed at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Vehicle(usize),
    Coordinator,
    World,
}

impl Target {
    pub fn label(&self) -> String {
        match self {
            Target::Vehicle(i) => format!("vehicle-{i}"),
            Target::Coordinator => "coordinator".into(),
            Target::World => "world".into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    Kill,
    Restart,
    /// The process's host loses its link to the others.
    Cut,
    /// The host's link comes back.
    Reconnect,
    /// The watchdog found the process hung and killed it.
    Hung,
    /// The process died unasked (killed from outside, or crashed).
    Died,
}

impl FaultKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Restart => "restart",
            FaultKind::Cut => "cut",
            FaultKind::Reconnect => "reconnect",
            FaultKind::Hung => "hung",
            FaultKind::Died => "died",
        }
    }

    /// True if the fault takes the target away (the others must notice).
    pub fn loses(&self) -> bool {
        matches!(
            self,
            FaultKind::Kill | FaultKind::Cut | FaultKind::Hung | FaultKind::Died
        )
    }
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub target: Target,
    pub kind: FaultKind,
    pub at_s: f64,
    pub tick: u64,
}

impl Fault {
    /// A fault on `target` at tick `tick` (simulated time `tick × dt`).
    pub fn at_tick(target: Target, kind: FaultKind, tick: u64, dt: f64) -> Fault {
        Fault {
            target,
            kind,
            at_s: tick as f64 * dt,
            tick,
        }
    }
}

/// Parses `P@T`.
pub fn parse_fault(spec: &str, kind: FaultKind, sc: &Scenario) -> Result<Fault, UsageError> {
    let flag = format!("--{}", kind.as_str());
    let (p, t) = spec.split_once('@').ok_or_else(|| {
        UsageError(format!(
            "{flag} {spec}: expected P@T, e.g. 2@30 or coordinator@40"
        ))
    })?;
    let target = match p {
        "coordinator" => Target::Coordinator,
        "world" => Target::World,
        id => {
            let i: usize = id.parse().map_err(|_| {
                UsageError(format!(
                    "{flag} {spec}: `{id}` is not a vehicle id, `coordinator` or `world`"
                ))
            })?;
            if i >= sc.vehicles {
                return Err(UsageError(format!(
                    "{flag} {spec}: vehicle {i} does not exist (the fleet has vehicles 0..{})",
                    sc.vehicles - 1
                )));
            }
            Target::Vehicle(i)
        }
    };
    if matches!(kind, FaultKind::Cut | FaultKind::Reconnect) && target == Target::World {
        return Err(UsageError(format!(
            "{flag} {spec}: the world's host is the hub of the link; cut a vehicle's or the coordinator's host"
        )));
    }
    if kind == FaultKind::Restart && target == Target::World {
        return Err(UsageError(format!(
            "{flag} {spec}: the world cannot be restarted (it owns the truth)"
        )));
    }
    let at_s: f64 = t
        .parse()
        .map_err(|_| UsageError(format!("{flag} {spec}: `{t}` is not a time in seconds")))?;
    if !(at_s.is_finite() && at_s >= 0.0 && at_s < sc.duration) {
        return Err(UsageError(format!(
            "{flag} {spec}: the time must be within the run, 0 ≤ T < {} s",
            sc.duration
        )));
    }
    let tick = (at_s / sc.dt).round().max(1.0) as u64;
    Ok(Fault::at_tick(target, kind, tick, sc.dt))
}
