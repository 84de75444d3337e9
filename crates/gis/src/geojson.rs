//! RFC 7946 GeoJSON writer: one [`Layer`] as a `FeatureCollection` in WGS84 longitude/latitude
//! (the only CRS RFC 7946 allows, so there is no `crs` member), each UTM coordinate
//! inverse-projected with [`pointcloud::utm::from_utm`] (sub-micrometre, see that module).
//!
//! - Longitudes and latitudes are written with [`DEGREE_DECIMALS`] = 8 decimals (trailing zeros
//!   dropped): 10⁻⁸° is 1.1 mm of latitude, finer than the data, as RFC 7946 §11.2 recommends
//!   rather than the 15-17 digits of an f64. Point heights (the third coordinate, metres, as
//!   §3.1.1 allows) keep [`HEIGHT_DECIMALS`] = 3 decimals (1 mm); GDAL then reports the CRS as
//!   EPSG:4979 (WGS84 with ellipsoidal heights) instead of EPSG:4326.
//! - Each feature has `"id"` = its index + 1 (the GeoPackage `fid` of the same feature) and
//!   `"properties"` with one member per field, in field order (null for a null or non-finite
//!   value). The collection carries the layer's `"name"` as a foreign member (§6.1), which GDAL
//!   reads as the layer name.
//! - Polygon rings are oriented exterior counter-clockwise, holes clockwise (§3.1.6).
//!
//! The text is deterministic (one feature per line) and is written to a temporary file in the
//! destination's folder, renamed over `path` when complete.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use pointcloud::utm::from_utm;

use crate::geometry::{Geometry, Layer, Value};
use crate::{GisError, UtmZone};

/// Decimals of longitudes and latitudes [deg].
pub const DEGREE_DECIMALS: usize = 8;
/// Decimals of point heights [m].
pub const HEIGHT_DECIMALS: usize = 3;

/// `v` with `d` decimals, trailing zeros (and a bare point) dropped, no negative zero.
fn fixed(v: f64, d: usize) -> String {
    let mut s = format!("{v:.d$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" { "0".into() } else { s }
}

/// `[lon,lat]` of a UTM position.
fn lon_lat(e: f64, n: f64, zone: UtmZone) -> String {
    let (lat, lon) = from_utm(e, n, zone);
    format!(
        "[{},{}]",
        fixed(lon, DEGREE_DECIMALS),
        fixed(lat, DEGREE_DECIMALS)
    )
}

fn positions(v: &[[f64; 2]], zone: UtmZone) -> String {
    let p: Vec<String> = v.iter().map(|p| lon_lat(p[0], p[1], zone)).collect();
    format!("[{}]", p.join(","))
}

/// The GeoJSON `geometry` object of a UTM geometry, in lon/lat.
pub fn geometry_json(g: &Geometry, zone: UtmZone) -> String {
    let coords = match g.oriented() {
        Geometry::Point(p) => {
            let (lat, lon) = from_utm(p[0], p[1], zone);
            format!(
                "[{},{},{}]",
                fixed(lon, DEGREE_DECIMALS),
                fixed(lat, DEGREE_DECIMALS),
                fixed(p[2], HEIGHT_DECIMALS)
            )
        }
        Geometry::LineString(v) => positions(&v, zone),
        Geometry::Polygon(rings) => {
            let r: Vec<String> = rings.iter().map(|r| positions(r, zone)).collect();
            format!("[{}]", r.join(","))
        }
    };
    format!(
        r#"{{"type":"{}","coordinates":{coords}}}"#,
        g.geometry_type().geojson_name()
    )
}

fn value_json(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Integer(i) => i.to_string(),
        Value::Real(r) => serde_json::to_string(r).unwrap_or_else(|_| "null".into()),
        Value::Text(s) => serde_json::Value::String(s.clone()).to_string(),
    }
}

/// The whole GeoJSON text of `layer` (see the module doc); the layer must be valid.
fn render(zone: UtmZone, layer: &Layer) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        r#"{{"type":"FeatureCollection","name":{},"features":["#,
        serde_json::Value::String(layer.name.clone())
    );
    for (i, f) in layer.features.iter().enumerate() {
        let props: Vec<String> = f
            .values
            .iter()
            .zip(&layer.fields)
            .map(|(v, fd)| {
                format!(
                    "{}:{}",
                    serde_json::Value::String(fd.name.clone()),
                    value_json(&v.normalised(fd.kind))
                )
            })
            .collect();
        let _ = write!(
            s,
            "{}\n{{\"type\":\"Feature\",\"id\":{},\"properties\":{{{}}},\"geometry\":{}}}",
            if i == 0 { "" } else { "," },
            i + 1,
            props.join(","),
            geometry_json(&f.geometry, zone)
        );
    }
    s.push_str("\n]}\n");
    s
}

/// Writes `layer` (UTM coordinates of `zone`) as an RFC 7946 GeoJSON file in WGS84 lon/lat (see
/// the module doc). The layer is checked first; an error names the path, the layer and the
/// feature, and leaves `path` untouched.
pub fn write_geojson(path: &Path, zone: UtmZone, layer: &Layer) -> Result<(), GisError> {
    layer.check().map_err(|p| GisError::Invalid {
        path: path.to_path_buf(),
        layer: layer.name.clone(),
        feature: p.feature,
        expected: p.expected,
        found: p.found,
    })?;
    let io = |source| GisError::Io {
        path: path.to_path_buf(),
        source,
    };
    let text = render(zone, layer);
    let mut tmp = pointcloud::atomic::temp_beside(path).map_err(io)?;
    tmp.write_all(text.as_bytes()).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Feature, Field, FieldKind, GeometryType};
    use pointcloud::utm::to_utm;

    const Z31: UtmZone = UtmZone {
        zone: 31,
        north: true,
    };

    #[test]
    fn fixed_decimals() {
        assert_eq!(fixed(0.457_500_004, 8), "0.4575");
        assert_eq!(fixed(41.0, 8), "41");
        assert_eq!(fixed(-0.000_000_001, 8), "0");
        assert_eq!(fixed(1.234_56, 3), "1.235");
    }

    /// A point made from known lon/lat comes back within the rounding (5·10⁻⁹°).
    #[test]
    fn lon_lat_round_trip_against_pointcloud_utm() {
        for &(lat, lon, zone) in &[
            (41.667, 0.4575, Z31),
            (
                -33.9,
                18.4,
                UtmZone {
                    zone: 34,
                    north: false,
                },
            ),
        ] {
            let (e, n) = to_utm(lat, lon, zone);
            let g = geometry_json(&Geometry::Point([e, n, 212.3456]), zone);
            let v: serde_json::Value = serde_json::from_str(&g).unwrap();
            let c = v["coordinates"].as_array().unwrap();
            assert!((c[0].as_f64().unwrap() - lon).abs() <= 5.1e-9, "{g}");
            assert!((c[1].as_f64().unwrap() - lat).abs() <= 5.1e-9, "{g}");
            assert_eq!(c[2].as_f64().unwrap(), 212.346);
            assert_eq!(v["type"], "Point");
        }
    }

    #[test]
    fn collection_is_rfc7946_and_deterministic() {
        let (e, n) = to_utm(41.667, 0.4575, Z31);
        // Clockwise on input: written counter-clockwise.
        let ring = vec![
            [e, n],
            [e, n + 2.0],
            [e + 1.0, n + 2.0],
            [e + 1.0, n],
            [e, n],
        ];
        let layer = Layer {
            name: "trees".into(),
            geometry_type: GeometryType::Polygon,
            fields: vec![
                Field::new("row", FieldKind::Text),
                Field::new("tree", FieldKind::Integer),
                Field::new("mass_kg", FieldKind::Real),
            ],
            features: vec![Feature {
                geometry: Geometry::Polygon(vec![ring]),
                values: vec![
                    Value::Text("r\"1".into()),
                    Value::Integer(4),
                    Value::Real(f64::NAN),
                ],
            }],
        };
        let text = render(Z31, &layer);
        assert_eq!(text, render(Z31, &layer));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["type"], "FeatureCollection");
        assert!(v.get("crs").is_none());
        let f = &v["features"][0];
        assert_eq!(f["id"], 1);
        assert_eq!(f["properties"]["row"], "r\"1");
        assert_eq!(f["properties"]["tree"], 4);
        assert!(f["properties"]["mass_kg"].is_null());
        let ring = f["geometry"]["coordinates"][0].as_array().unwrap();
        assert_eq!(ring.len(), 5);
        assert_eq!(ring[0], ring[4]);
        let pts: Vec<[f64; 2]> = ring
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        assert!(
            crate::geometry::signed_area(&pts) > 0.0,
            "exterior CCW in lon/lat"
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("trees.geojson");
        write_geojson(&p, Z31, &layer).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
        let mut bad = layer.clone();
        bad.features[0].values.truncate(1);
        let e = write_geojson(&dir.path().join("bad.geojson"), Z31, &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.geojson") && e.contains("feature 0"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
