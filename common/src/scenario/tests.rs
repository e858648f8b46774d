//! The scenario's parsing, validation and round trips.

use super::*;

fn key_of(err: ScenarioError) -> String {
    match err {
        ScenarioError::Invalid { key, .. } => key,
        other => panic!("expected an Invalid error, got {other:?}"),
    }
}

#[test]
fn with_value_sets_any_key_checked_as_a_file_is() {
    let sc = Scenario::builtin("paper-fig5a").unwrap();
    let s = sc.with_value("tracking.beta1", "0.5").unwrap();
    assert_eq!(s.tracking.beta1, 0.5);
    let s = s.with_value("tracking.strategy", "sigmoid").unwrap();
    assert_eq!(s.tracking.strategy, Strategy::Sigmoid);
    let s = s
        .with_value("formation.adaptive_radius", "[60, 140]")
        .unwrap();
    assert_eq!(s.formation.adaptive_radius, Some([60.0, 140.0]));
    let s = s.with_value("seed", "7").unwrap();
    assert_eq!(s.seed, 7);
    // Everything else is untouched.
    assert_eq!(
        s.with_value("seed", &sc.seed.to_string()).unwrap().vehicle,
        sc.vehicle
    );
    let err = |k: &str, v: &str| sc.with_value(k, v).unwrap_err().to_string();
    let e = err("tracking.beta9", "1");
    assert!(
        e.contains("tracking.beta9") && e.contains("unknown field"),
        "{e}"
    );
    let e = err("tracking.beta1", "fast");
    assert!(
        e.contains("tracking.beta1") && e.contains("invalid type"),
        "{e}"
    );
    let e = err("dt", "-1");
    assert!(e.contains("`dt`"), "{e}");
    let e = err("level.x", "1");
    assert!(e.contains("not a section"), "{e}");
    let e = err("tracking..beta1", "1");
    assert!(e.contains("dotted key"), "{e}");
    let e = err("vehicles", "");
    assert!(e.contains("no value"), "{e}");
}

#[test]
fn builtins_validate_and_round_trip() {
    for name in BUILTIN_NAMES {
        let s = Scenario::builtin(name).unwrap();
        s.validate().unwrap();
        let back = Scenario::from_toml(&s.to_toml()).unwrap();
        assert_eq!(back, s, "{name}");
    }
    assert!(Scenario::builtin("nope").is_none());
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let err = Scenario::from_toml("vehicles = 5\n[formation]\nradiuss = 3\n").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("radiuss"), "{msg}");
    assert!(msg.starts_with("line 3"), "{msg}");
}

macro_rules! rejects {
    ($name:ident, $text:expr, $key:expr) => {
        #[test]
        fn $name() {
            let err = Scenario::from_toml($text).unwrap_err();
            let msg = err.to_string();
            assert_eq!(key_of(err), $key, "for {:?}", $text);
            assert!(msg.contains($key), "{msg}");
        }
    };
}
rejects!(rejects_two_vehicles, "vehicles = 2", "vehicles");
rejects!(
    rejects_zero_radius,
    "[formation]\nradius = 0.0",
    "formation.radius"
);
rejects!(
    rejects_negative_radius,
    "[formation]\nradius = -5.0",
    "formation.radius"
);
rejects!(rejects_zero_dt, "dt = 0.0", "dt");
rejects!(rejects_negative_dt, "dt = -0.01", "dt");
rejects!(
    rejects_unstable_heading_loop_by_dt,
    "dt = 0.05",
    "vehicle.k_omega"
);
rejects!(
    rejects_unstable_heading_loop_by_gain,
    "[vehicle]\nk_omega = 200.0",
    "vehicle.k_omega"
);
rejects!(rejects_nan, "level = nan", "level");
rejects!(
    rejects_infinity,
    "[tracking]\nbeta2 = inf",
    "tracking.beta2"
);
rejects!(
    rejects_certain_dropout,
    "[sensor]\ndropout = 1.0",
    "sensor.dropout"
);
rejects!(
    rejects_inverted_adaptive_bounds,
    "[formation]\nadaptive_radius = [150.0, 40.0]",
    "formation.adaptive_radius"
);
rejects!(
    rejects_adaptive_minimum_inside_the_safety_margin,
    "[formation]\nadaptive_radius = [5.0, 40.0]",
    "formation.adaptive_radius"
);
rejects!(
    rejects_zero_fit_window,
    "[tracking]\nfit_window = 0.0",
    "tracking.fit_window"
);
rejects!(
    rejects_negative_kf_memory,
    "[tracking]\nkf_memory = -1.0",
    "tracking.kf_memory"
);
rejects!(
    rejects_negative_fit_memory,
    "[tracking]\nfit_memory = -2.0",
    "tracking.fit_memory"
);
rejects!(
    rejects_zero_isocline_speed_max,
    "[tracking]\nisocline_speed_max = 0.0",
    "tracking.isocline_speed_max"
);
rejects!(
    rejects_isocline_feed_forward_without_field_rate,
    "[tracking]\nisocline_feed_forward = true",
    "tracking.isocline_feed_forward"
);

#[test]
fn beyond_paper_keys_round_trip() {
    let mut s = Scenario::default();
    s.formation.adaptive_radius = Some([40.0, 150.0]);
    s.tracking.bias_correction = true;
    s.tracking.strategy = Strategy::GradientKf;
    let back = Scenario::from_toml(&s.to_toml()).unwrap();
    assert_eq!(back, s);
    assert_eq!(Strategy::parse("gradient-kf"), Some(Strategy::GradientKf));
    for st in Strategy::ALL {
        assert_eq!(Strategy::parse(st.as_str()), Some(st));
    }
}

rejects!(
    rejects_zero_terrain_scale,
    "[terrain]\nscale = 0.0",
    "terrain.scale"
);
rejects!(
    rejects_negative_climb_gain,
    "[tracking]\nclimb_gain = -1.0",
    "tracking.climb_gain"
);

#[test]
fn control_form_defaults_to_unit_free_and_paper_runs_use_the_paper_form() {
    assert_eq!(Scenario::default().tracking.control, ControlForm::UnitFree);
    for name in BUILTIN_NAMES {
        let s = Scenario::builtin(name).unwrap();
        assert_eq!(s.tracking.control, ControlForm::Paper, "{name}");
    }
    let s = Scenario::from_toml(
        "[tracking]\ncontrol = \"paper\"\n[terrain]\nscale = -1.0\noffset = 3.5\n",
    )
    .unwrap();
    assert_eq!(s.tracking.control, ControlForm::Paper);
    assert_eq!((s.terrain.scale, s.terrain.offset), (-1.0, 3.5));
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    for c in [ControlForm::Paper, ControlForm::UnitFree] {
        assert_eq!(ControlForm::parse(c.as_str()), Some(c));
    }
    assert!(Scenario::from_toml("[tracking]\ncontrol = \"metric\"\n").is_err());
}

rejects!(
    rejects_grid_without_file,
    "[terrain]\nkind = \"grid\"",
    "terrain.file"
);

rejects!(rejects_zero_comms_slot, "[comms]\nslot = 0.0", "comms.slot");
rejects!(
    rejects_loss_above_one,
    "[comms]\nloss_max = 1.5",
    "comms.loss_max"
);
rejects!(
    rejects_negative_loss,
    "[comms]\nloss_p0 = -0.1",
    "comms.loss_p0"
);
rejects!(
    rejects_loss_falling_with_range,
    "[comms]\nloss_p0 = 0.5\nloss_max = 0.2",
    "comms.loss_max"
);
rejects!(
    rejects_zero_range,
    "[comms]\nmax_range = 0.0",
    "comms.max_range"
);
rejects!(
    rejects_zero_sound_speed,
    "[comms]\nsound_speed = 0.0",
    "comms.sound_speed"
);
rejects!(
    rejects_bad_coordinator_site,
    "[comms]\ncoordinator = \"boat\"",
    "comms.coordinator"
);
rejects!(
    rejects_coordinator_on_missing_vehicle,
    "[comms]\ncoordinator = \"vehicle-5\"",
    "comms.coordinator"
);
rejects!(
    rejects_acoustic_gateway_without_position,
    "[comms]\nmodel = \"acoustic\"",
    "comms.gateway"
);
rejects!(
    rejects_slot_shorter_than_packet_and_flight,
    "[comms]\nmodel = \"acoustic\"\ngateway = [0.0, 0.0]\nslot = 0.5",
    "comms.slot"
);
rejects!(
    rejects_order_missing_a_vehicle,
    "[comms]\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\"]",
    "comms.order"
);
rejects!(
    rejects_order_with_duplicate,
    "[comms]\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\", \"vehicle-4\"]",
    "comms.order"
);
rejects!(
    rejects_host_vehicle_in_order,
    "[comms]\ncoordinator = \"vehicle-1\"\norder = [\"coordinator\", \"vehicle-0\", \"vehicle-1\", \"vehicle-2\", \"vehicle-3\", \"vehicle-4\"]",
    "comms.order"
);

#[test]
fn unknown_link_model_is_a_parse_error_on_its_line() {
    let err = Scenario::from_toml("[comms]\nmodel = \"optical\"\n").unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.starts_with("line 2") && msg.contains("optical"),
        "{msg}"
    );
    let err = Scenario::from_toml("[comms]\nslots = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("slots"), "{err}");
}

#[test]
fn comms_absent_is_ideal_and_round_trips() {
    let s = Scenario::default();
    assert_eq!(s.comms.model, LinkModelKind::Ideal);
    assert!(!s.to_toml().contains("[comms]"));
    let text = "[comms]\nmodel = \"acoustic\"\ngateway = [10.0, -5.0]\nloss_p0 = 0.05\n\
                loss_max = 0.3\naccess = \"aloha\"\nloss_curve = \"logistic\"\nseed = 7\n";
    let s = Scenario::from_toml(text).unwrap();
    assert_eq!(s.comms.model, LinkModelKind::Acoustic);
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
}

#[test]
fn wrong_type_is_a_parse_error_with_line() {
    let err = Scenario::from_toml("seed = 1\nvehicles = \"five\"\n").unwrap_err();
    match err {
        ScenarioError::Parse { line, message } => {
            assert_eq!(line, Some(2));
            assert!(message.contains("invalid type"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn critical_ratio_matches_closed_form() {
    // N = 4: π/(8 sin(π/4)) = π/(4√2)
    let r = Scenario::critical_pursuit_ratio(4);
    assert!((r - std::f64::consts::PI / (4.0 * 2f64.sqrt())).abs() < 1e-12);
}

/// `[current]` and `[onboard]`.
mod ocean {
    use super::*;

    fn rejected_key(text: &str) -> String {
        match Scenario::from_toml(text) {
            Err(ScenarioError::Invalid { key, reason }) => {
                let msg = format!("`{key}`: {reason}");
                assert!(msg.contains(&key), "{msg}");
                key
            }
            other => panic!("expected an Invalid error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn no_current_by_default_and_the_toml_is_unchanged() {
        let s = Scenario::default();
        assert!(s.current.is_none());
        assert!(!s.onboard.current_estimate);
        let t = s.to_toml();
        assert!(!t.contains("current") && !t.contains("onboard"), "{t}");
    }

    #[test]
    fn current_sections_round_trip() {
        let text = "[onboard]\ncurrent_estimate = true\n\
                    [current]\nvelocity = [10.0, -20.0]\n\
                    [current.tidal]\ndirection = 1.0\namplitude = 50.0\nperiod = 20.0\n\
                    [current.vortex]\ncentre = [0.0, 0.0]\nspeed = 30.0\nradius = 500.0\n\
                    [current.shear]\ndirection = 0.5\nspeed = 20.0\ncentre = [1.0, 2.0]\nwidth = 100.0\n";
        let s = Scenario::from_toml(text).unwrap();
        let c = s.current.as_ref().unwrap();
        assert_eq!(c.velocity, [10.0, -20.0]);
        assert_eq!(c.tidal.as_ref().unwrap().phase, 0.0);
        assert!(s.onboard.current_estimate);
        assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn bad_currents_name_their_key() {
        let cases = [
            ("[current]\nvelocity = [600.0, 0.0]", "current.velocity"),
            ("[current]\nvelocity = [nan, 0.0]", "current.velocity"),
            (
                "[current.grid]\nu = \"u.asc\"\nv = \"v.asc\"\nscale = nan",
                "current.grid.scale",
            ),
            ("[current.grid]\nu = \"\"\nv = \"v.asc\"", "current.grid.u"),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 50.0\nperiod = -3.0",
                "current.tidal.period",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 50.0\nperiod = 0.0",
                "current.tidal.period",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = -5.0\nperiod = 10.0",
                "current.tidal.amplitude",
            ),
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 700.0\nperiod = 10.0",
                "current.tidal.amplitude",
            ),
            (
                "[current.vortex]\ncentre = [0.0, 0.0]\nspeed = 30.0\nradius = 0.0",
                "current.vortex.radius",
            ),
            (
                "[current.vortex]\ncentre = [0.0, 0.0]\nspeed = -650.0\nradius = 10.0",
                "current.vortex.speed",
            ),
            (
                "[current.shear]\ndirection = 0.0\nspeed = 20.0\ncentre = [0.0, 0.0]\nwidth = -1.0",
                "current.shear.width",
            ),
            (
                "[current]\nvelocity = [300.0, 0.0]\n[current.tidal]\ndirection = 0.0\namplitude = 300.0\nperiod = 10.0",
                "current",
            ),
            ("[onboard]\ncurrent_tau = 0.0", "onboard.current_tau"),
            ("[navigation]\nfix_interval = 0.0", "navigation.fix_interval"),
            ("[field_motion]\nvelocity = [0.0, 650.0]", "field_motion.velocity"),
            ("[field_motion]\nrotation_rate = inf", "field_motion.rotation_rate"),
            ("[navigation]\nfix_interval = -5.0", "navigation.fix_interval"),
            ("[navigation]\ndrift_rate = -1.0", "navigation.drift_rate"),
            ("[navigation]\nfix_noise = nan", "navigation.fix_noise"),
        ];
        for (text, key) in cases {
            assert_eq!(rejected_key(text), key, "{text}");
        }
        // A slower vehicle makes the same current too fast.
        assert_eq!(
            rejected_key("[vehicle]\nv_max = 50.0\n[current]\nvelocity = [0.0, 60.0]"),
            "current.velocity"
        );
        // Missing and unknown keys are parse errors naming the key.
        for (text, word) in [
            (
                "[current.tidal]\ndirection = 0.0\namplitude = 5.0",
                "period",
            ),
            ("[current]\nspeed = 3.0", "speed"),
        ] {
            let err = Scenario::from_toml(text).unwrap_err().to_string();
            assert!(err.contains(word), "{err}");
        }
    }
}

/// `with_values` applies every pair and then validates once: pairs that
/// are only valid together pass in either order, and every order of the
/// same pairs gives the same scenario.
#[test]
fn with_values_in_any_order_give_the_same_scenario() {
    let sc = Scenario::builtin("paper-fig5a").unwrap();
    let pairs = [
        ("comms.model", "acoustic"),
        ("comms.coordinator", "vehicle-0"),
        ("tracking.beta1", "55"),
        ("formation.radius", "120"),
    ];
    let parsed: Vec<(String, toml::Value)> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), parse_value(k, v).unwrap()))
        .collect();
    // Alone, the first pair is refused: the acoustic model with a gateway
    // coordinator needs the gateway's position.
    let alone = sc.with_values(&parsed[..1]).unwrap_err().to_string();
    assert!(alone.contains("comms.gateway"), "{alone}");
    let forward = sc.with_values(&parsed).unwrap();
    let mut reversed = parsed.clone();
    reversed.reverse();
    assert_eq!(sc.with_values(&reversed).unwrap(), forward);
    let rotated: Vec<_> = parsed[2..].iter().chain(&parsed[..2]).cloned().collect();
    assert_eq!(sc.with_values(&rotated).unwrap(), forward);
    assert_eq!(forward.comms.model, LinkModelKind::Acoustic);
    assert_eq!(forward.comms.host(), Some(0));
    assert_eq!(forward.tracking.beta1, 55.0);
    assert_eq!(forward.formation.radius, 120.0);
    // The error names the pair's own key, in any position.
    let bad = [
        parsed[0].clone(),
        (
            "tracking.beta1".to_string(),
            parse_value("k", "fast").unwrap(),
        ),
        parsed[1].clone(),
    ];
    let e = sc.with_values(&bad).unwrap_err().to_string();
    assert!(
        e.contains("tracking.beta1") && e.contains("invalid type"),
        "{e}"
    );
}

/// `[survey]` takes its levels as a list, a range or a resolution, round
/// trips through TOML, and names the key of a bad value.
#[test]
fn survey_levels_in_three_forms_and_bad_ones_named() {
    let base = "vehicles = 5\n[survey]\n";
    for (levels, want) in [
        ("[550.0, 600.0]", LevelsConfig::List(vec![550.0, 600.0])),
        (
            "{ from = 500.0, to = 700.0, step = 100.0 }",
            LevelsConfig::Range {
                from: 500.0,
                to: 700.0,
                step: 100.0,
            },
        ),
        (
            "{ resolution = 50.0 }",
            LevelsConfig::Resolution { resolution: 50.0 },
        ),
    ] {
        let sc = Scenario::from_toml(&format!("{base}levels = {levels}\n")).unwrap();
        let s = sc.survey.as_ref().unwrap();
        assert_eq!(s.levels, want);
        assert_eq!(s.pattern, Pattern::Isoclines);
        assert_eq!(Scenario::from_toml(&sc.to_toml()).unwrap(), sc);
    }
    let rejected = |extra: &str| {
        let e = Scenario::from_toml(&format!("{base}{extra}\n"))
            .unwrap_err()
            .to_string();
        e
    };
    let e = rejected("levels = { from = 500.0, to = 700.0, step = 0.0 }");
    assert!(
        e.contains("survey.levels.step") && e.contains("not be 0"),
        "{e}"
    );
    let e = rejected("levels = [600.0]\nbudget_km = 0.0");
    assert!(e.contains("survey.budget_km"), "{e}");
    let e = rejected("levels = []");
    assert!(e.contains("survey.levels"), "{e}");
    let e = rejected("levels = { form = 500.0, to = 700.0, step = 10.0 }");
    assert!(e.contains("from = A, to = B, step = S"), "{e}");
    let e = rejected("levels = [600.0]\npattern = \"spiral\"");
    assert!(e.contains("spiral"), "{e}");
    // --set reaches the section, which the base scenario leaves out.
    let sc = Scenario::builtin("paper-fig5a")
        .unwrap()
        .with_value("survey.levels", "[3000.0, 4000.0]")
        .unwrap();
    assert_eq!(
        sc.survey.unwrap().levels,
        LevelsConfig::List(vec![3000.0, 4000.0])
    );
}

#[test]
fn fitting_the_water_is_on_for_grids_unless_asked_otherwise() {
    let sc = Scenario::builtin("paper-fig5a").unwrap();
    assert_eq!(sc.formation.fit_water, FitWater::Auto);
    assert!(!sc.fits_water(), "the paper's analytic field");
    assert_eq!(sc.reach_radius(), sc.formation.radius);
    let mut grid = sc.clone();
    grid.terrain.kind = TerrainKind::Grid;
    grid.terrain.file = Some("any.asc".into());
    assert!(grid.fits_water());
    assert_eq!(grid.reach_radius(), 0.25 * grid.formation.radius);
    let off = grid.with_value("formation.fit_water", "off").unwrap();
    assert!(!off.fits_water());
    let on = sc.with_value("formation.fit_water", "on").unwrap();
    assert!(on.fits_water());
    let e = sc
        .with_value("formation.fit_water", "sometimes")
        .unwrap_err()
        .to_string();
    assert!(e.contains("formation.fit_water"), "{e}");
    for bad in ["0", "-0.5", "1.5", "nan"] {
        let e = sc
            .with_value("formation.water_min_radius", bad)
            .unwrap_err();
        assert_eq!(key_of(e), "formation.water_min_radius", "{bad}");
    }
}

/// `tracking.trace_reach`: 0 by default (the whole trace); negative,
/// not finite, or shorter than the lookahead the lookahead strategy reads
/// is refused, naming the key; the value round-trips.
#[test]
fn trace_reach_is_checked_and_round_trips() {
    assert_eq!(Scenario::default().tracking.trace_reach, 0.0);
    for bad in [
        "[tracking]\ntrace_reach = -1.0\n",
        "[tracking]\ntrace_reach = nan\n",
        "[tracking]\nstrategy = \"lookahead\"\nlookahead_length = 80.0\ntrace_reach = 40.0\n",
    ] {
        match Scenario::from_toml(bad) {
            Err(ScenarioError::Invalid { key, .. }) => assert_eq!(key, "tracking.trace_reach"),
            other => panic!("{bad:?}: {other:?}"),
        }
    }
    let s = Scenario::from_toml("[tracking]\ntrace_reach = 40.0\n").unwrap();
    assert_eq!(s.tracking.trace_reach, 40.0);
    assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
}
