//! The methods a comparison runs: the paper's three strategies and the
//! additions beyond it, each as a change to a base scenario.

use fleet_common::scenario::{Scenario, Strategy};

/// One row of the comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    Paper(Strategy),
    BiasCorrected,
    Adaptive,
    GradientKf,
}

impl Method {
    pub const ALL: [Method; 6] = [
        Method::Paper(Strategy::NormalTangent),
        Method::Paper(Strategy::Sigmoid),
        Method::Paper(Strategy::Lookahead),
        Method::BiasCorrected,
        Method::Adaptive,
        Method::GradientKf,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Method::Paper(s) => s.as_str(),
            Method::BiasCorrected => "bias-corrected",
            Method::Adaptive => "adaptive-radius",
            Method::GradientKf => "gradient-kf",
        }
    }
}

/// Default bounds of the adaptive method, × r_P.
pub const ADAPTIVE_DEFAULT: [f64; 2] = [0.4, 1.5];

/// `base` run with method `m` (`bounds`: the adaptive method's, if given).
pub fn with_method(base: &Scenario, m: Method, bounds: Option<[f64; 2]>) -> Scenario {
    let mut sc = base.clone();
    sc.tracking.bias_correction = false;
    sc.formation.adaptive_radius = None;
    match m {
        Method::Paper(s) => sc.tracking.strategy = s,
        Method::BiasCorrected => {
            sc.tracking.strategy = Strategy::NormalTangent;
            sc.tracking.bias_correction = true;
        }
        Method::Adaptive => {
            sc.tracking.strategy = Strategy::NormalTangent;
            let r = sc.formation.radius;
            sc.formation.adaptive_radius =
                Some(bounds.unwrap_or([ADAPTIVE_DEFAULT[0] * r, ADAPTIVE_DEFAULT[1] * r]));
        }
        Method::GradientKf => sc.tracking.strategy = Strategy::GradientKf,
    }
    sc
}
