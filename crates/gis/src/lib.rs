//! # gis — the map outputs a GIS opens
//!
//! The last stage of the orchard deliverable: per-fruit points, per-tree polygons and per-row
//! lines, in the UTM frame the pipeline works in, written as
//! - an OGC GeoPackage 1.3 ([`write_geopackage`], [`gpkg`]): an SQLite file with one feature
//!   table per [`Layer`], in the data's own CRS (EPSG 326zz / 327zz, [`utm_epsg`]), so QGIS or a
//!   sprayer's planning software lays it over other layers without reprojection;
//! - RFC 7946 GeoJSON ([`write_geojson`], [`geojson`]): WGS84 longitude/latitude, as the RFC
//!   requires, inverse-projected with [`pointcloud::utm::from_utm`].
//!
//! The crate knows nothing about trees or fruit: a [`Layer`] is a name, a geometry type, typed
//! [`Field`]s and [`Feature`]s with one [`Value`] per field. Both writers are deterministic (the
//! same layers give the same bytes) and write to a temporary file in the destination's folder
//! that is renamed over it when complete.
//!
//! ```
//! use gis::{Field, FieldKind, Geometry, GeometryType, Layer, UtmZone, Value};
//! let zone = UtmZone { zone: 31, north: true };
//! let mut fruit = Layer::new(
//!     "fruit",
//!     GeometryType::Point,
//!     vec![Field::new("tree", FieldKind::Integer), Field::new("diameter_mm", FieldKind::Real)],
//! );
//! fruit.push(Geometry::Point([301_254.2, 4_615_730.8, 1.6]), vec![Value::Integer(1), Value::Real(71.5)]);
//! let dir = tempfile::tempdir()?;
//! gis::write_geopackage(&dir.path().join("orchard.gpkg"), zone, &[fruit.clone()])?;
//! gis::write_geojson(&dir.path().join("fruit.geojson"), zone, &fruit)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod error;
pub mod geojson;
pub mod geometry;
pub mod gpkg;

pub use error::GisError;
pub use geojson::write_geojson;
pub use geometry::{Feature, Field, FieldKind, Geometry, GeometryType, Layer, Value};
pub use gpkg::write_geopackage;
pub use pointcloud::utm::UtmZone;

/// The EPSG code of a WGS84 UTM zone: 32600 + zone in the north, 32700 + zone in the south
/// (EPSG:32631 is "WGS 84 / UTM zone 31N", EPSG:32719 "WGS 84 / UTM zone 19S").
pub fn utm_epsg(zone: UtmZone) -> u32 {
    (if zone.north { 32600 } else { 32700 }) + u32::from(zone.zone)
}

/// The EPSG code of WGS84 geographic coordinates (GeoJSON's only CRS).
pub const EPSG_WGS84: u32 = 4326;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsg_numbers_of_utm_zones() {
        let z = |zone, north| UtmZone { zone, north };
        assert_eq!(utm_epsg(z(31, true)), 32631);
        assert_eq!(utm_epsg(z(1, true)), 32601);
        assert_eq!(utm_epsg(z(60, true)), 32660);
        assert_eq!(utm_epsg(z(19, false)), 32719);
        assert_eq!(utm_epsg(z(1, false)), 32701);
        // Lleida (the thesis orchards) is zone 31N.
        assert_eq!(utm_epsg(UtmZone::of(41.667, 0.4575)), 32631);
    }
}
