//! The tests that only drive the reference loop (no process starts): the
//! paper's runs, forming, the unit-free law, real terrain and the AUV-scale
//! missions, as modules of one test binary.

mod auv;
mod forming;
mod model_output;
mod output;
mod paper_scenarios;
mod real_terrain;
mod units;
