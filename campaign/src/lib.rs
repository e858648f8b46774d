//! Campaigns: a base scenario swept over axes of scenario keys and seeds,
//! run in parallel in the reference loop (or as fleets), resumed after an
//! interruption, sliced into shards for a cluster and merged back
//! ([`sweep`]); and every method compared on the same scenarios and seeds
//! ([`compare`]); and the survey patterns against each other over seeds
//! and terrains ([`survey`]).

pub mod compare;
mod method;
mod seeded;
pub mod survey;
pub mod sweep;

/// The mode a campaign's runs take: the in-process reference loop, or each
/// a real fleet in lockstep (the same figures, byte for byte).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RunMode {
    /// In one process, on every core (the default).
    #[default]
    Reference,
    /// Every case a fleet of processes over IPC, with its own fleet name.
    Lockstep,
}

impl RunMode {
    /// As on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            RunMode::Reference => "reference",
            RunMode::Lockstep => "lockstep",
        }
    }
}

impl From<RunMode> for fleet_launcher::options::Mode {
    fn from(m: RunMode) -> Self {
        match m {
            RunMode::Reference => fleet_launcher::options::Mode::Reference,
            RunMode::Lockstep => fleet_launcher::options::Mode::Lockstep,
        }
    }
}
