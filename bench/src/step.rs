//! `bench step`: the coordinator's step as the fleet grows, with the
//! whole trace of the paper and with `tracking.trace_reach`, and what the
//! reach changes in the tracking (docs/long-missions.md).

use super::*;
use crate::lockstep::timed_reference_figures;

/// The fleet sizes measured.
const SIZES: [usize; 3] = [5, 32, 64];

/// `tracking.trace_reach` measured against the whole trace: two trace
/// steps (enough for the normal-tangent law, which reads the closest
/// point), and the lookahead's default length, ten steps.
const REACHES: [f64; 2] = [10.0, 50.0];

/// The coordinator's step per tick at N = 5, 32 and 64 in the lockstep
/// throughput set-up (the polygon's sides kept near N = 5's), each with
/// the whole trace and with each of [`REACHES`], timed in the reference loop; the
/// ratios to N = 5, and the RMS distance of both. 0, or 1 on an error.
pub fn run_step(quick: bool) -> i32 {
    match step_lines(quick) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("bench: {e}");
            1
        }
    }
}

fn step_lines(quick: bool) -> Result<(), BenchError> {
    let duration = if quick { 10.0 } else { 60.0 };
    let mut at5 = [0.0; 3];
    for n in SIZES {
        let sc = lockstep_scenario(n, duration);
        let terrain = fleet_world::terrain::load_terrain(&sc.terrain, Path::new("."))
            .map_err(|e| UsageError(format!("terrain: {e}")))?;
        for (k, reach) in [0.0, REACHES[0], REACHES[1]].into_iter().enumerate() {
            let mut sc = sc.clone();
            sc.tracking.trace_reach = reach;
            let (wall, step, fig) = timed_reference_figures(&sc, &terrain)?;
            let us = step.as_secs_f64() * 1e6 / sc.ticks().max(1) as f64;
            let name = if reach > 0.0 {
                format!("_reach{reach}")
            } else {
                String::new()
            };
            line(
                &format!("reference_no_rows{name}_ticks_per_s"),
                Some(n),
                sc.ticks() as f64 / wall.as_secs_f64(),
                "ticks/s",
            );
            line(&format!("coordinator_step{name}_us"), Some(n), us, "us");
            line(
                &format!("rms_distance{name}_rel"),
                Some(n),
                fig.rms_distance / sc.formation.radius,
                "ratio",
            );
            if n == 5 {
                at5[k] = us;
            } else {
                line(
                    &format!("coordinator_step{name}_n{n}_over_n5"),
                    None,
                    us / at5[k],
                    "ratio",
                );
            }
        }
    }
    Ok(())
}
