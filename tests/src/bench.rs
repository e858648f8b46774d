//! `launch.sh bench` (performance issue; not yet written).

/// Runs the benchmark suite; returns the exit status.
pub fn run(_quick: bool) -> i32 {
    eprintln!("bench: not implemented yet");
    2
}
