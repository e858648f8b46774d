//! The mathematics of a seabed survey by a fleet of underwater vehicles.
//!
//! A *survey* here is a fleet's attempt to chart the isobaths (lines of equal
//! depth, or isoclines of any measured field) of an area and to map the
//! seabed from what its vehicles read along the way. Each reading is a
//! position in metres (`x` east, `y` north) and the field's value there, in
//! field units (metres of height for bathymetry), sometimes with the
//! field's gradient. This crate holds the pure mathematics of planning such
//! a survey and of judging its result; it does no I/O and knows nothing of
//! the processes that fly the vehicles.
//!
//! Two patterns of survey are compared. An *isocline-following* survey
//! visits a ladder of levels ([`ladder`]: which levels, and the visiting
//! order that keeps the climbs between them short) and follows each level's
//! isocline. A *lawnmower* survey ([`lawnmower`]) flies parallel transects
//! over a rectangle, each vehicle mowing its own strip or all of them side
//! by side; [`lawnmower::spacing_for_path`] picks the lane spacing that
//! spends the same path length as another survey, so the two can be
//! compared for equal effort.
//!
//! The *map* ([`map`]) reconstructs the field on a regular [`grid`] from the
//! scattered readings by natural-neighbour interpolation (Sibson's, or his
//! C¹ variant that uses gradients), inside the convex hull of the readings
//! only. The *chart* is the set of isolines drawn from a map by marching
//! squares ([`contour`]); [`chart`] measures how far a charted isoline is
//! from the true one and how much of the true one it found, and
//! [`geojson`] writes charts out. The *metrics* ([`metrics`]) compare a map
//! with the true field cell by cell: RMSE, percentiles, the error on steep
//! ground, and the share of cells meeting the IHO S-44 Order 1a depth
//! uncertainty.
//!
//! Conventions: lengths and coordinates in metres, angles in radians
//! anticlockwise from east, field values in field units; grids have row 0
//! at their southern edge. Bad input (NaN readings, empty sets, zero-size
//! grids) is reported through typed errors or skipped and counted, never a
//! panic.

#![warn(missing_docs, unreachable_pub, missing_debug_implementations)]

pub mod chart;
pub mod contour;
pub mod geojson;
pub mod grid;
pub mod ladder;
pub mod lawnmower;
pub mod map;
pub mod metrics;
