//! The link model in the reference loop (docs/comms.md): `model = "ideal"`
//! written out changes nothing (the same `vehicles.csv` as the recorded
//! paper runs); the acoustic model is deterministic per seed, with and
//! without a vehicle killed, and differs from ideal links; `auv-hills` on a
//! 6 s TDMA cycle with 10 % loss forms, reaches the isobath and goes round
//! it within the bounds; the delay-aware coordination beats the naive one;
//! a killed vehicle is left out by its silence, a live one (nearly) never
//! (the numbers are printed).

use fleet_common::scenario::{LinkModelKind, Scenario};
use fleet_sim::{run_reference, RefKill, RefSim};
use fleet_tests::scratch::Scratch;
use fleet_world::terrain::load_terrain;
use std::path::Path;

/// The run's `vehicles.csv`, its sha256, and its metrics.
fn run(
    sc: &Scenario,
    tag: &str,
    kills: &[RefKill],
) -> (Vec<u8>, String, fleet_common::rundir::Metrics) {
    let terrain = load_terrain(&sc.terrain, Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    let dir = Scratch::new(tag);
    let m = run_reference(sc, terrain, dir.path(), kills, |_, _, _| {}).unwrap();
    let csv = dir.path().join("vehicles.csv");
    (std::fs::read(&csv).unwrap(), crate::golden::sha256(&csv), m)
}

fn auv_hills() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/auv-hills.toml");
    Scenario::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn explicit_ideal_links_change_nothing() {
    for name in ["paper-fig5a", "paper-fig5b"] {
        let want = crate::golden::pin(&format!("--scenario {name}")).sha256;
        let base = Scenario::builtin(name).unwrap();
        // Every acoustic key set, but the model ideal: none of them counts.
        let text = format!(
            "{}\n[comms]\nmodel = \"ideal\"\nloss_p0 = 0.5\nloss_max = 0.9\nslot = 3.0\nmax_range = 10.0\n",
            base.to_toml()
        );
        let sc = Scenario::from_toml(&text).unwrap();
        assert_eq!(sc.comms.model, LinkModelKind::Ideal);
        let (_, sha, _) = run(&sc, name, &[]);
        assert_eq!(sha, want, "{name}");
    }
}

/// `auv-hills` on a 6 s TDMA cycle with 10 % loss: the coordinator on
/// vehicle 0, 5 slots (coordinator, vehicles 1-4) of 1.2 s; the formation
/// is always within range.
fn acoustic_auv(seed: u64) -> Scenario {
    let mut sc = auv_hills();
    sc.comms.model = LinkModelKind::Acoustic;
    sc.comms.coordinator = "vehicle-0".into();
    sc.comms.slot = 1.2;
    sc.comms.loss_p0 = 0.1;
    sc.comms.loss_max = 0.1;
    sc.comms.seed = Some(seed);
    sc.validate().unwrap();
    sc
}

#[test]
fn acoustic_reference_runs_are_deterministic_with_and_without_a_kill() {
    let short = |mut sc: Scenario| {
        sc.duration = 4000.0;
        sc
    };
    let ideal = run(&short(auv_hills()), "ideal", &[]).0;
    let kill = [RefKill {
        id: 2,
        tick: 20_000,
    }];
    for kills in [&[][..], &kill[..]] {
        let (a, _, _) = run(&short(acoustic_auv(1)), "ac-a", kills);
        let (b, _, _) = run(&short(acoustic_auv(1)), "ac-b", kills);
        let (c, _, _) = run(&short(acoustic_auv(2)), "ac-c", kills);
        assert_eq!(a, b, "same seed, kills {kills:?}");
        assert_ne!(a, c, "another link seed, kills {kills:?}");
        assert_ne!(a, ideal);
    }
}

#[test]
fn auv_hills_on_a_six_second_tdma_cycle_with_ten_percent_loss() {
    let sc = acoustic_auv(1);
    let (_, _, m) = run(&sc, "auv-acoustic", &[]);
    let t = &m.tracking;
    println!(
        "auv-hills, 6 s TDMA, 10 % loss: rms {:.4} r_P, p95 {:.4} r_P, max {:.2} m, coverage {:.4}, \
         first contact {:.0} s, loop {:?} s, radius rms {:.4}",
        t.rms_distance_rel.unwrap_or(f64::NAN),
        t.p95_distance_rel.unwrap_or(f64::NAN),
        t.max_distance.unwrap_or(f64::NAN),
        t.coverage.unwrap_or(f64::NAN),
        t.first_contact_s.unwrap_or(f64::NAN),
        t.loop_time_s,
        m.formation.rms_radius_error_rel.unwrap_or(f64::NAN),
    );
    // The bounds with bias correction (auv-hills has it): RMS ≤ 3 % of
    // r_P, coverage ≥ 0.98, radius error ≤ 3 %.
    assert!(t.first_contact_s.is_some(), "never reached the isobath");
    assert!(t.rms_distance_rel.unwrap() <= 0.03);
    assert!(t.coverage.unwrap() >= 0.98, "coverage {:?}", t.coverage);
    assert!(t.loop_time_s.is_some(), "did not go all the way round");
    assert!(m.formation.rms_radius_error_rel.unwrap() <= 0.03);
}

/// The delay-aware coordination (reports and leader points propagated from
/// their time stamps) against the naive one (the newest message as it
/// stands), on 6 s and 12 s cycles with 10 % loss: nearer the isobath and a
/// rounder polygon on both.
#[test]
fn delay_aware_coordination_beats_the_naive_one() {
    use fleet_common::scenario::Coordination;
    for slot in [1.2, 2.4] {
        let figures = |coordination| {
            let mut sc = acoustic_auv(1);
            sc.comms.slot = slot;
            sc.comms.coordination = coordination;
            let m = run(&sc, "aware-naive", &[]).2;
            (
                m.tracking.rms_distance_rel.unwrap_or(f64::INFINITY),
                m.formation.rms_radius_error_rel.unwrap_or(f64::INFINITY),
                m.tracking.coverage.unwrap_or(0.0),
            )
        };
        let aware = figures(Coordination::DelayAware);
        let naive = figures(Coordination::Naive);
        println!(
            "cycle {:.0} s: delay-aware RMS {:.4} radius {:.4} coverage {:.3}; naive RMS {:.4} radius {:.4} coverage {:.3}",
            5.0 * slot,
            aware.0,
            aware.1,
            aware.2,
            naive.0,
            naive.1,
            naive.2
        );
        assert!(
            aware.0 < naive.0 && aware.1 < naive.1,
            "cycle {}: {aware:?} {naive:?}",
            5.0 * slot
        );
    }
}

/// Steps `sc` in the reference loop; `each` sees every tick's status.
fn step_all(
    sc: &Scenario,
    kill: Option<(usize, u64)>,
    mut each: impl FnMut(u64, &fleet_coordinator::Status, &[bool]),
) -> fleet_coordinator::links::LinkStats {
    let terrain = load_terrain(&sc.terrain, Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut sim = RefSim::new(sc, terrain);
    for tick in 0..sc.ticks() {
        if let Some((id, at)) = kill {
            if tick == at {
                sim.world.alive[id] = false;
            }
        }
        let status = sim.control();
        each(tick, &status, &sim.world.alive);
        sim.advance();
    }
    sim.links.expect("acoustic links").stats
}

#[test]
fn a_killed_vehicle_is_dropped_by_its_silence_within_three_cycles() {
    let mut sc = acoustic_auv(1);
    sc.duration = 4000.0;
    let cycle_ticks = (6.0 / sc.dt).round() as u64;
    let kill_tick = 30_017;
    let mut dropped_at = None;
    let mut false_drops = 0;
    let mut was_active = [true; 5];
    let stats = step_all(&sc, Some((2, kill_tick)), |tick, status, alive| {
        for i in 0..5 {
            let active = status.active.contains(&i) || status.joining.contains(&i);
            if was_active[i] && !active {
                if alive[i] {
                    false_drops += 1;
                } else if dropped_at.is_none() {
                    dropped_at = Some(tick);
                }
            }
            was_active[i] = active;
        }
    });
    println!("kill at tick {kill_tick}: dropped at {dropped_at:?}, live vehicles dropped {false_drops}, {stats:?}");
    let at = dropped_at.expect("vehicle 2 never dropped");
    assert!(
        at > kill_tick && at - kill_tick <= 3 * cycle_ticks,
        "dropped {} ticks after the kill",
        at - kill_tick
    );
    assert!(stats.lost > 0 && stats.reports_received < stats.reports_sent);
    assert_eq!(stats.collisions, 0, "TDMA packets collided");
    assert_eq!(false_drops, 0, "a live vehicle was left out");
}

/// Two hours at 30 % loss. A vehicle whose own reports alone counted would
/// be left out whenever three in a row were lost: p³ = 2.7 % of its sends,
/// about 130 times in 4800 sends. The heard bits of the others cut that by
/// more than ten times; they cannot make it zero while a dead vehicle must
/// be left out within three cycles (docs/comms.md).
#[test]
fn two_hours_at_thirty_percent_loss_rarely_leave_a_live_vehicle_out() {
    let mut sc = acoustic_auv(3);
    sc.duration = 7200.0;
    sc.comms.loss_p0 = 0.3;
    sc.comms.loss_max = 0.3;
    let mut was_active = [true; 5];
    let mut false_drops = 0u64;
    let stats = step_all(&sc, None, |_, status, _| {
        for (i, was) in was_active.iter_mut().enumerate() {
            let active = status.active.contains(&i) || status.joining.contains(&i);
            if *was && !active {
                false_drops += 1;
            }
            *was = active;
        }
    });
    let own_reports_alone = stats.reports_sent as f64 * 0.3f64.powi(3);
    println!(
        "30 % loss, 7200 s: live vehicles left out {false_drops} (own reports alone: about {own_reports_alone:.0}), {stats:?}"
    );
    assert!(stats.lost * 10 > stats.reports_sent * 2, "{stats:?}");
    assert!(
        (false_drops as f64) * 10.0 < own_reports_alone,
        "{false_drops} live vehicles left out"
    );
}

#[test]
fn aloha_packets_collide_and_runs_stay_deterministic() {
    let aloha = |seed| {
        let mut sc = acoustic_auv(seed);
        sc.duration = 2000.0;
        sc.comms.access = fleet_common::scenario::Access::Aloha;
        sc.comms.aloha_interval = 6.0;
        sc.comms.packet_duration = Some(0.8);
        sc.validate().unwrap();
        sc
    };
    let a = step_all(&aloha(1), None, |_, _, _| {});
    let b = step_all(&aloha(1), None, |_, _, _| {});
    println!("ALOHA: {a:?}");
    assert_eq!(a, b);
    assert!(a.collisions > 0, "{a:?}");
    assert_eq!(run(&aloha(1), "al-a", &[]).0, run(&aloha(1), "al-b", &[]).0);
}

/// Runs `launch`, a run too short to reach the isobath (it exits 3, no
/// contact; anything else but 0 is a failure); `run` checks that it left
/// nothing behind.
fn run_short(launch: fleet_tests::harness::Launch) -> fleet_tests::harness::Ran {
    let a = launch.command_line();
    let f = launch.run();
    assert!(
        matches!(f.status.code(), Some(0) | Some(3)),
        "{a:?}: {}\n{}",
        f.status,
        f.stderr
    );
    f
}

/// The coordinator's active count in the last row of `formation.csv`.
fn final_active(dir: &Path) -> usize {
    let text = std::fs::read_to_string(dir.join("formation.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "active").unwrap();
    let last = text.lines().last().unwrap();
    last.split(',').nth(col).unwrap().parse().unwrap()
}

/// The process fleet over iceoryx2 (world, five vehicle processes, the
/// coordinator deciding behind the links) equals the reference loop byte
/// for byte with acoustic links: TDMA with the coordinator on vehicle 0,
/// with and without a vehicle killed (and left out by its silence), and
/// ALOHA with collisions and a gateway. Each lockstep recording replays
/// exactly.
#[test]
fn lockstep_over_ipc_equals_the_reference_loop_with_acoustic_links() {
    use fleet_tests::harness::{args, run_launcher, Launch};
    use std::time::Duration;
    let dir = Scratch::new("ac-lock");
    // Formed by about 1100 s, climbing toward the isobath after.
    let mut tdma = acoustic_auv(3);
    tdma.duration = 1500.0;
    let mut aloha = tdma.clone();
    aloha.comms.access = fleet_common::scenario::Access::Aloha;
    aloha.comms.aloha_interval = 6.0;
    aloha.comms.packet_duration = Some(0.8);
    aloha.comms.coordinator = "gateway".into();
    aloha.comms.gateway = Some([-2000.0, -1000.0]);
    aloha.validate().unwrap();
    for (name, sc, kill) in [
        ("tdma", &tdma, None),
        ("tdma-kill", &tdma, Some("2@1300")),
        ("aloha", &aloha, None),
    ] {
        let file = dir.join(&format!("{name}.toml"));
        std::fs::write(&file, sc.to_toml()).unwrap();
        let mut csv = Vec::new();
        for mode in ["reference", "lockstep"] {
            let tag = format!("ac-{name}-{mode}");
            let mut launch = Launch::new(&tag).scenario(&file).mode(mode);
            if mode == "lockstep" {
                launch = launch.args(&["--record"]);
            }
            if let Some(k) = kill {
                launch = launch.args(&["--kill", k]);
            }
            let ran = run_short(launch);
            let out = &ran.out;
            csv.push(std::fs::read(out.join("vehicles.csv")).unwrap());
            if kill.is_some() {
                assert_eq!(
                    final_active(out),
                    4,
                    "{tag}: the killed vehicle is left out"
                );
            }
            if mode == "lockstep" {
                let r = run_launcher(
                    &fleet_tests::harness::sibling_exe("coordinator"),
                    &args(&["--replay", out.join("bus.rec").to_str().unwrap()]),
                    Duration::from_secs(120),
                );
                assert!(
                    r.status.success() && r.stdout.contains("replay matched on every tick"),
                    "{tag}: {}\n{}{}",
                    r.status,
                    r.stdout,
                    r.stderr
                );
            }
        }
        assert!(csv[0].len() > 500_000, "{name}: {} bytes", csv[0].len());
        assert!(
            csv[0] == csv[1],
            "{name}: lockstep vehicles.csv differs from the reference loop's"
        );
        println!(
            "{name}: lockstep equals the reference loop ({} bytes)",
            csv[0].len()
        );
    }
}

/// A realtime fleet (×50) on the same TDMA links: the coordinator decides
/// behind them on the reports that came in time, and the pentagon forms:
/// it is keeping formation by the end of 2400 s. Lockstep forms at about
/// 1100 s. A realtime fleet on a busy host gets its reports later: a
/// vehicle not scheduled for three TDMA cycles of wall time is dropped
/// for silence until it reports again, and a report 50 ticks late is
/// refused. At ×100 those are 180 ms and 50 ms of wall time, which a CPU
/// hog beside the suite's other tests exceeded (two reports refused, the
/// pentagon still forming at 1500 s); at ×50 they are twice that, and the
/// run leaves the formation 1300 s of margin. Nothing rejected, nothing
/// left behind.
#[test]
fn a_realtime_fleet_forms_over_acoustic_links() {
    // A wall-clock run whose timing is checked: one such fleet at a time.
    let _turn = fleet_tests::harness::wall_clock_turn();
    use fleet_tests::harness::Launch;
    let dir = Scratch::new("ac-rt");
    let mut sc = acoustic_auv(3);
    sc.duration = 2400.0;
    let file = dir.join("rt.toml");
    std::fs::write(&file, sc.to_toml()).unwrap();
    let r = run_short(
        Launch::new("ac-rt")
            .scenario(&file)
            .mode("realtime")
            .args(&["--speed", "50"]),
    );
    let out = &r.out;
    let s = r.summary();
    assert_eq!(s.messages.rejected, 0);
    assert_eq!(s.vehicles.final_active, 5);
    assert_eq!(s.final_phase.as_deref(), Some("keeping"), "{s:?}");
    assert_eq!(final_active(out), 5, "no live vehicle left out at the end");
}
