//! The benchmark's targets and `bench --check`: every figure the bench
//! prints is also kept here, and `--check` compares those that have a
//! target with it, prints one line per target and makes the bench exit
//! non-zero when one is missed. Targets live here, not in the test suite:
//! a shared or busy machine moves speed figures, and a test must not fail
//! for that. `docs/benchmarks.md` lists the same table.

use std::sync::Mutex;

/// One printed figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    pub measure: String,
    pub vehicles: Option<usize>,
    /// The placement it was measured at, where the bench compares them.
    pub placement: Option<String>,
    pub value: f64,
}

/// How a figure is compared with its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    AtLeast(f64),
    Below(f64),
}

impl Bound {
    fn met(self, v: f64) -> bool {
        match self {
            Bound::AtLeast(t) => v >= t,
            Bound::Below(t) => v < t,
        }
    }

    fn describe(self) -> String {
        match self {
            Bound::AtLeast(t) => format!("≥ {t}"),
            Bound::Below(t) => format!("< {t}"),
        }
    }
}

/// A target: `measure` at `vehicles` must meet `bound`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub measure: &'static str,
    pub vehicles: Option<usize>,
    /// The placement it applies to (`None`: a figure measured once).
    pub placement: Option<&'static str>,
    pub bound: Bound,
    /// Which bench run measures it.
    pub run: Run,
}

/// The bench run that measures a target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Run {
    /// `bench` (and `bench --quick`).
    Fleet,
    /// `bench --hosts SPEC`.
    Hosts,
}

/// The targets (docs/benchmarks.md, "Checking the targets").
pub const TARGETS: &[Target] = &[
    Target {
        measure: "reference_ticks_per_s",
        vehicles: Some(5),
        placement: None,
        bound: Bound::AtLeast(50_000.0),
        run: Run::Fleet,
    },
    Target {
        measure: "reference_no_rows_ticks_per_s",
        vehicles: Some(5),
        placement: None,
        bound: Bound::AtLeast(200_000.0),
        run: Run::Fleet,
    },
    Target {
        measure: "sweep_1000_runs_wall_s",
        vehicles: Some(5),
        placement: None,
        bound: Bound::Below(60.0),
        run: Run::Fleet,
    },
    Target {
        measure: "lockstep_over_floor",
        vehicles: Some(5),
        placement: None,
        bound: Bound::AtLeast(0.7),
        run: Run::Fleet,
    },
    Target {
        measure: "lockstep_n32_over_n5",
        vehicles: Some(32),
        placement: None,
        bound: Bound::AtLeast(0.125),
        run: Run::Fleet,
    },
    // The lockstep fleet at the machine's wake-up floor, with the
    // placement chosen by `--cpus auto` (docs/benchmarks.md, "Placement").
    Target {
        measure: "lockstep_ticks_per_s",
        vehicles: Some(5),
        placement: Some("auto"),
        bound: Bound::AtLeast(8_000.0),
        run: Run::Fleet,
    },
    Target {
        measure: "lockstep_over_floor",
        vehicles: Some(5),
        placement: Some("auto"),
        bound: Bound::AtLeast(0.9),
        run: Run::Fleet,
    },
    Target {
        measure: "lockstep_n32_over_n5",
        vehicles: Some(32),
        placement: Some("auto"),
        bound: Bound::AtLeast(1.0 / 6.0),
        run: Run::Fleet,
    },
    Target {
        measure: "realtime_latency_p99_us",
        vehicles: Some(5),
        placement: Some("auto"),
        bound: Bound::Below(200.0),
        run: Run::Fleet,
    },
    Target {
        measure: "realtime_cpu_percent",
        vehicles: Some(5),
        placement: Some("auto"),
        bound: Bound::Below(5.0),
        run: Run::Fleet,
    },
    Target {
        measure: "peak_rss_mb",
        vehicles: Some(5),
        placement: None,
        bound: Bound::Below(32.0),
        run: Run::Fleet,
    },
    Target {
        measure: "recording_cost_percent",
        vehicles: Some(5),
        placement: None,
        bound: Bound::Below(10.0),
        run: Run::Fleet,
    },
    Target {
        measure: "lockstep_live_over_plain",
        vehicles: Some(5),
        placement: None,
        bound: Bound::AtLeast(0.9),
        run: Run::Fleet,
    },
    Target {
        measure: "realtime_latency_p99_viewed_over_plain",
        vehicles: Some(5),
        placement: None,
        bound: Bound::Below(1.1),
        run: Run::Fleet,
    },
    Target {
        measure: "cross_host_latency_p99_us",
        vehicles: Some(5),
        placement: None,
        bound: Bound::Below(10_000.0),
        run: Run::Hosts,
    },
];

static MEASURED: Mutex<Vec<Measured>> = Mutex::new(Vec::new());

/// Keeps a printed figure for [`check`].
pub fn keep(measure: &str, vehicles: Option<usize>, placement: Option<&str>, value: f64) {
    if let Ok(mut m) = MEASURED.lock() {
        m.push(Measured {
            measure: measure.to_string(),
            vehicles,
            placement: placement.map(str::to_string),
            value,
        });
    }
}

/// Everything kept so far.
pub fn measured() -> Vec<Measured> {
    MEASURED.lock().map(|m| m.clone()).unwrap_or_default()
}

/// One target's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub target: Target,
    /// The last value measured for it, if any.
    pub value: Option<f64>,
}

impl Verdict {
    pub fn met(&self) -> bool {
        self.value.is_some_and(|v| self.target.bound.met(v))
    }

    /// `check reference_ticks_per_s (N = 5): 87795 ≥ 50000 met`.
    pub fn line(&self) -> String {
        let n = match (self.target.vehicles, self.target.placement) {
            (Some(n), Some(p)) => format!(" (N = {n}, {p})"),
            (Some(n), None) => format!(" (N = {n})"),
            (None, Some(p)) => format!(" ({p})"),
            (None, None) => String::new(),
        };
        let value = self
            .value
            .map(|v| format!("{v:.4}"))
            .unwrap_or_else(|| "not measured".into());
        let verdict = if self.met() { "met" } else { "MISSED" };
        format!(
            "check {}{n}: {value} {} {verdict}",
            self.target.measure,
            self.target.bound.describe()
        )
    }
}

/// The verdicts of the targets of `run` against `measured`.
pub fn verdicts(run: Run, measured: &[Measured]) -> Vec<Verdict> {
    TARGETS
        .iter()
        .filter(|t| t.run == run)
        .map(|t| Verdict {
            target: *t,
            value: measured
                .iter()
                .rev()
                .find(|m| {
                    m.measure == t.measure
                        && m.vehicles == t.vehicles
                        && m.placement.as_deref() == t.placement
                })
                .map(|m| m.value),
        })
        .collect()
}

/// Prints the verdicts of `run` on stderr; the exit status: 0 when every
/// target is met, 1 otherwise.
pub fn check(run: Run) -> i32 {
    let v = verdicts(run, &measured());
    for x in &v {
        eprintln!("{}", x.line());
    }
    let missed = v.iter().filter(|x| !x.met()).count();
    if missed == 0 {
        eprintln!("check: all {} targets met", v.len());
        0
    } else {
        eprintln!("check: {missed} of {} targets missed", v.len());
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(measure: &str, vehicles: Option<usize>, value: f64) -> Measured {
        Measured {
            measure: measure.into(),
            vehicles,
            placement: None,
            value,
        }
    }

    #[test]
    fn a_met_target_a_missed_one_and_a_missing_one() {
        let got = vec![
            m("reference_ticks_per_s", Some(5), 87_795.0),
            m("reference_ticks_per_s", Some(32), 8_644.0),
            Measured {
                placement: Some("auto".into()),
                ..m("realtime_cpu_percent", Some(5), 6.02)
            },
            m("realtime_cpu_percent", Some(5), 1.0),
        ];
        let v = verdicts(Run::Fleet, &got);
        let by = |name: &str| v.iter().find(|x| x.target.measure == name).unwrap();
        assert!(by("reference_ticks_per_s").met());
        assert_eq!(by("reference_ticks_per_s").value, Some(87_795.0));
        assert!(!by("realtime_cpu_percent").met());
        assert!(by("realtime_cpu_percent").line().ends_with("MISSED"));
        assert!(!by("lockstep_n32_over_n5").met());
        assert!(by("lockstep_n32_over_n5").line().contains("not measured"));
        assert!(v.iter().all(|x| x.target.run == Run::Fleet));
    }

    #[test]
    fn bounds_are_strict_where_they_say_below() {
        assert!(Bound::AtLeast(0.125).met(0.125));
        assert!(!Bound::Below(5.0).met(5.0));
        assert!(Bound::Below(5.0).met(4.99));
    }
}
