//! One run of the fleet, the library behind `launch.sh`: the options and
//! how they resolve into one validated scenario ([`options`], [`fault`],
//! [`resolve`]), the [`plan`] checked before anything starts, its
//! execution ([`execute`]): the processes under their supervisor or the
//! in-process reference loop, and its end ([`finish`]: the summary and the
//! plots); placement on the CPUs, runs across hosts, the live bridge and
//! the report.

mod child;
pub mod error;
pub mod execute;
pub mod fault;
mod finish;
pub mod hosts;
pub mod live;
pub mod options;
pub mod placement;
pub mod plan;
pub mod procs;
mod progress;
pub mod report;
pub mod resolve;
pub mod supervisor;
mod survey;

pub use error::{Outcome, RunError};
pub use execute::execute;
pub use finish::no_contact_reason;
pub use plan::{plan, Plan};
