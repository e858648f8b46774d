//! `compare` (every method on the same runs); `sweep` calls its library
//! directly.

use fleet_campaign::compare::CompareArgs;

/// Runs the comparison; 2 for options it cannot run.
pub(crate) fn compare(c: &CompareArgs) -> i32 {
    match fleet_campaign::compare::run(c) {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
