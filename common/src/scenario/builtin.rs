//! The paper's runs, built in by name (docs/method.md §9).

use super::{ControlForm, Scenario, Strategy, TerrainKind};

impl Scenario {
    /// A built-in scenario by name (docs/method.md §9).
    pub fn builtin(name: &str) -> Option<Scenario> {
        let base = Scenario::default();
        let mut s = match name {
            "paper-fig5a" => base,
            "paper-fig5b" => {
                let mut s = base;
                s.terrain.kind = TerrainKind::Rugged;
                s
            }
            "paper-fig5c" => {
                let mut s = base;
                s.tracking.beta1 = 200.0;
                s
            }
            "paper-fig6a" => {
                let mut s = base;
                s.tracking.strategy = Strategy::Sigmoid;
                // v_T = 200: a loop takes about 53 s.
                s.duration = 80.0;
                s
            }
            "paper-fig6b" => {
                let mut s = base;
                s.tracking.strategy = Strategy::Lookahead;
                s
            }
            _ => return None,
        };
        // The paper's runs reproduce the paper's method.
        s.tracking.bias_correction = false;
        s.tracking.control = ControlForm::Paper;
        s.name = name.to_string();
        Some(s)
    }
}
/// Names of the built-in scenarios.
pub const BUILTIN_NAMES: [&str; 5] = [
    "paper-fig5a",
    "paper-fig5b",
    "paper-fig5c",
    "paper-fig6a",
    "paper-fig6b",
];
