//! The method's properties, checked from outside the crate: Wachspress
//! interpolation, the isocline trace, the active set, the unit-free law.

mod interp_props;
mod isocline_trace;
mod membership;
mod unit_free;
