//! The world's files: ESRI ASCII, GeoTIFF and NetCDF terrain (valid and hostile
//! fixtures), and current grids.

mod currents;
mod geotiff_files;
#[cfg(feature = "netcdf")]
mod netcdf_files;
mod terrain_files;
