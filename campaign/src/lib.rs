//! Campaigns: a base scenario swept over axes of scenario keys and seeds,
//! run in parallel in the reference loop (or as fleets), resumed after an
//! interruption, sliced into shards for a cluster and merged back
//! ([`sweep`]); and every method compared on the same scenarios and seeds
//! ([`compare`]).

pub mod compare;
mod seeded;
pub mod sweep;
