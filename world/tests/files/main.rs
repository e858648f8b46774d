//! The world's files: ESRI ASCII and GeoTIFF terrain (valid and hostile
//! fixtures), and current grids.

mod currents;
mod geotiff_files;
mod terrain_files;
