//! The names the fleet's processes go by: their iceoryx2 node names, the
//! `target` of a fault, and the stem of their files in the run directory
//! (`<node>.log`, `ipc-<node>.json`).

/// The node name of vehicle `id`.
pub fn vehicle_node(id: usize) -> String {
    format!("vehicle-{id}")
}
/// The world process.
pub const WORLD_NODE: &str = "world";
/// The coordinator process.
pub const COORDINATOR_NODE: &str = "coordinator";
/// The launcher, which creates the fleet's services and watches them.
pub const LAUNCHER_NODE: &str = "launcher";
