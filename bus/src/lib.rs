//! The fleet's bus: the messages its processes exchange over iceoryx2
//! (one file per direction of travel), the services and ports that carry
//! them, the gate that checks every message before it is used, liveness
//! (heartbeats and the watchdog), the process kit every fleet binary shares
//! (its command line, logging, time modes, CPU meter) and the recording of
//! the bus. This is the only crate that touches iceoryx2.

pub mod gate;
pub mod ipc;
pub mod msg;
pub mod process;
pub mod record;
pub mod watchdog;
