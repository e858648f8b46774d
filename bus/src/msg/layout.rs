//! The layout fingerprint every sample carries in its iceoryx2 user header.
//!
//! On one machine iceoryx2 itself refuses a process built with another
//! message type (the `type_name`, size and alignment must match). Across
//! hosts the link tunnel copies a sample's bytes into the other host's
//! domain, so a peer with the same sizes but another field order, another
//! endianness or another float format would be read as garbage. The
//! fingerprint hashes what a reader relies on: every message type's name,
//! size, alignment and field offsets, the byte order of an integer and the
//! bit pattern of a float. A receiver refuses (and counts) a sample whose
//! fingerprint is not its own.

use super::{
    Command, FaultSignal, Heartbeat, Report, SetpointEntry, SetpointFrame, StatusMsg, TruthFrame,
    VehicleTruth,
};
use std::mem::{align_of, offset_of, size_of};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a, 64 bit, of `bytes`: a short stable hash (also of names).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = FNV_OFFSET;
    fnv(&mut h, bytes);
    h
}

/// FNV-1a, 64 bit, continued over `bytes`.
fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

macro_rules! describe {
    ($h:expr, $t:ty, [$($f:ident),*]) => {{
        fnv($h, stringify!($t).as_bytes());
        fnv($h, &(size_of::<$t>() as u64).to_ne_bytes());
        fnv($h, &(align_of::<$t>() as u64).to_ne_bytes());
        $(
            fnv($h, stringify!($f).as_bytes());
            fnv($h, &(offset_of!($t, $f) as u64).to_ne_bytes());
        )*
    }};
}

fn compute() -> u64 {
    let mut h = FNV_OFFSET;
    // Byte order and number formats, in native representation: a peer that
    // differs hashes other bytes.
    fnv(&mut h, &0x0102_0304_0506_0708u64.to_ne_bytes());
    fnv(&mut h, &1.5f64.to_ne_bytes());
    fnv(&mut h, &(size_of::<usize>() as u64).to_ne_bytes());
    describe!(
        &mut h,
        VehicleTruth,
        [x, y, theta, value, flags, _pad, v, omega]
    );
    describe!(&mut h, TruthFrame, [tick, sent_ns, flags, n, vehicles]);
    describe!(
        &mut h,
        Report,
        [tick, vehicle, flags, x, y, theta, measurement]
    );
    describe!(&mut h, Command, [tick, vehicle, _pad, sent_ns, v, omega]);
    describe!(&mut h, SetpointEntry, [kind, _pad, a, b]);
    describe!(&mut h, SetpointFrame, [tick, phase, n, entries]);
    describe!(
        &mut h,
        StatusMsg,
        [
            tick,
            phase,
            n_active,
            flags,
            pieces,
            curve_len,
            n_joining,
            active,
            centroid,
            desired,
            radius_error,
            angle_error,
            field_at_centre,
            radius,
            curve
        ]
    );
    describe!(&mut h, FaultSignal, [tick, index, _pad]);
    describe!(&mut h, Heartbeat, [tick, seq]);
    h
}

/// This build's fingerprint (computed once).
pub fn fingerprint() -> u64 {
    static F: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *F.get_or_init(compute)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fingerprint_is_stable_within_a_build_and_not_trivial() {
        assert_eq!(fingerprint(), compute());
        assert_ne!(fingerprint(), 0);
        assert_ne!(fingerprint(), FNV_OFFSET);
    }

    #[test]
    fn a_different_byte_order_gives_a_different_fingerprint() {
        // What a big-endian peer hashes first instead of our marker.
        let mut ours = FNV_OFFSET;
        let mut theirs = ours;
        fnv(&mut ours, &0x0102_0304_0506_0708u64.to_ne_bytes());
        fnv(
            &mut theirs,
            &0x0102_0304_0506_0708u64.swap_bytes().to_ne_bytes(),
        );
        assert_ne!(ours, theirs);
    }
}
