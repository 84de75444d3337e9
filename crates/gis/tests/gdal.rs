//! The GeoPackage and GeoJSON writers read back by GDAL (through pyogrio, which bundles it):
//! layer names, geometry types, feature counts, field values, the CRS (EPSG:32631 for the
//! GeoPackage, EPSG:4326 for GeoJSON, EPSG:4979 with heights) and coordinates — UTM metres as written, and lon/lat within
//! 10⁻⁷° of `pointcloud::utm::from_utm`. Skipped with a message when pyogrio is missing, unless
//! `FRUITCLOUD_REQUIRE_PEERS=1`.

#[path = "../../../tests/support/mod.rs"]
mod support;

use gis::{Feature, Field, FieldKind, Geometry, GeometryType, Layer, UtmZone, Value};
use pointcloud::utm::{from_utm, to_utm};
use serde_json::Value as Json;

const ZONE: UtmZone = UtmZone {
    zone: 31,
    north: true,
};

/// Prints, for each layer of a file, GDAL's view of it as JSON: name, geometry type, CRS,
/// feature count, field names, field values and the geometries' coordinates (decoded from the
/// WKB GDAL returns).
const READ: &str = r#"
import json, struct, sys
import pyogrio
from pyogrio.raw import read

def coords(b):
    b = bytes(b)
    off = [0]
    def u32():
        v = struct.unpack_from('<I', b, off[0]); off[0] += 4; return v[0]
    def f64s(n):
        v = struct.unpack_from('<%dd' % n, b, off[0]); off[0] += 8 * n; return list(v)
    assert b[0] == 1, 'little-endian WKB expected'
    off[0] = 1
    t = u32()
    z = t > 1000 or bool(t & 0x80000000)
    base = (t & 0xffff) % 1000
    dim = 3 if z else 2
    if base == 1:
        return f64s(dim)
    if base == 2:
        return [f64s(dim) for _ in range(u32())]
    if base == 3:
        return [[f64s(dim) for _ in range(u32())] for _ in range(u32())]
    raise ValueError('unexpected WKB type %d' % t)

def plain(v):
    v = v.item() if hasattr(v, 'item') else v
    return None if isinstance(v, float) and v != v else v

out = {}
path = sys.argv[1]
for name, gtype in pyogrio.list_layers(path).tolist():
    info = pyogrio.read_info(path, layer=name)
    meta, fids, geom, fields = read(path, layer=name)
    out[name] = {
        'geometry_type': gtype,
        'crs': info['crs'],
        'features': int(info['features']),
        'fields': list(meta['fields']),
        'values': [[plain(v) for v in col] for col in fields],
        'coords': [coords(g) for g in geom],
    }
print(json.dumps(out))
"#;

fn origin() -> (f64, f64) {
    to_utm(41.6672, 0.4581, ZONE)
}

fn layers() -> Vec<Layer> {
    let (e0, n0) = origin();
    let fruit = Layer {
        name: "fruit".into(),
        geometry_type: GeometryType::Point,
        fields: vec![
            Field::new("row", FieldKind::Text),
            Field::new("tree", FieldKind::Integer),
            Field::new("diameter_mm", FieldKind::Real),
        ],
        features: (0..7)
            .map(|i| {
                let f = f64::from(i);
                Feature {
                    geometry: Geometry::Point([e0 + 0.7 * f, n0 + 0.1 * f, 1.2 + 0.05 * f]),
                    values: vec![
                        Value::Text(format!("r{}", i % 2 + 1)),
                        Value::Integer(i64::from(i / 3)),
                        if i == 5 {
                            Value::Null
                        } else {
                            Value::Real(68.5 + f)
                        },
                    ],
                }
            })
            .collect(),
    };
    let trees = Layer {
        name: "trees".into(),
        geometry_type: GeometryType::Polygon,
        fields: vec![
            Field::new("tree", FieldKind::Integer),
            Field::new("mass_kg", FieldKind::Real),
        ],
        features: (0..3)
            .map(|t| {
                let x = e0 + 2.0 * f64::from(t);
                let ring = vec![
                    [x, n0 - 0.8],
                    [x + 1.9, n0 - 0.8],
                    [x + 1.9, n0 + 0.9],
                    [x, n0 + 0.9],
                    [x, n0 - 0.8],
                ];
                Feature {
                    geometry: Geometry::Polygon(vec![ring]),
                    values: vec![
                        Value::Integer(i64::from(t)),
                        Value::Real(12.25 * f64::from(t + 1)),
                    ],
                }
            })
            .collect(),
    };
    let rows = Layer {
        name: "rows".into(),
        geometry_type: GeometryType::LineString,
        fields: vec![Field::new("row", FieldKind::Text)],
        features: vec![Feature {
            geometry: Geometry::LineString(vec![[e0, n0], [e0 + 6.0, n0 + 0.05]]),
            values: vec![Value::Text("r1".into())],
        }],
    };
    vec![fruit, trees, rows]
}

/// GDAL's view of `file` (see [`READ`]); GDAL must not warn about it (`Warning 1: ...` lines or
/// Python warnings on stderr).
fn read(py: &std::path::Path, file: &std::path::Path) -> Json {
    let out = std::process::Command::new(py)
        .args(["-W", "always", "-c", READ, file.to_str().unwrap()])
        .env("CPL_LOG_ERRORS", "ON")
        .output()
        .expect("spawn python");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "pyogrio failed on {}:\n{stderr}",
        file.display()
    );
    assert!(
        !stderr.to_ascii_lowercase().contains("warning") && !stderr.contains("ERROR"),
        "GDAL complained about {}:\n{stderr}",
        file.display()
    );
    serde_json::from_slice(&out.stdout).expect("reader output is JSON")
}

#[test]
fn gdal_reads_the_geopackage_in_utm() {
    let Some(py) = support::peer_python(&["pyogrio"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("orchard.gpkg");
    let layers = layers();
    gis::write_geopackage(&path, ZONE, &layers).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    gis::write_geopackage(&path, ZONE, &layers).unwrap();
    assert_eq!(
        bytes,
        std::fs::read(&path).unwrap(),
        "rewrite is byte-identical"
    );

    let got = read(&py, &path);
    let names: Vec<&String> = got.as_object().unwrap().keys().collect();
    assert_eq!(names.len(), 3, "{got}");
    for (layer, gtype) in [
        ("fruit", "Point Z"),
        ("trees", "Polygon"),
        ("rows", "LineString"),
    ] {
        let l = &got[layer];
        assert_eq!(l["crs"], "EPSG:32631", "{layer}: {l}");
        assert_eq!(l["geometry_type"], gtype, "{layer}");
    }
    let fruit = &got["fruit"];
    assert_eq!(fruit["features"], 7);
    assert_eq!(
        fruit["fields"],
        serde_json::json!(["row", "tree", "diameter_mm"])
    );
    assert_eq!(fruit["values"][0][3], "r2");
    assert_eq!(fruit["values"][1][6], 2);
    assert_eq!(fruit["values"][2][2], 70.5);
    assert!(fruit["values"][2][5].is_null(), "null diameter: {fruit}");
    let (e0, n0) = origin();
    let c = &fruit["coords"][4];
    assert!((c[0].as_f64().unwrap() - (e0 + 2.8)).abs() < 1e-9, "{c}");
    assert!((c[1].as_f64().unwrap() - (n0 + 0.4)).abs() < 1e-9, "{c}");
    assert!((c[2].as_f64().unwrap() - 1.4).abs() < 1e-9, "{c}");
    let trees = &got["trees"];
    assert_eq!(trees["features"], 3);
    assert_eq!(trees["values"][1], serde_json::json!([12.25, 24.5, 36.75]));
    let ring = trees["coords"][2][0].as_array().unwrap();
    assert_eq!(ring.len(), 5);
    assert!((ring[1][0].as_f64().unwrap() - (e0 + 5.9)).abs() < 1e-9);
    assert_eq!(got["rows"]["features"], 1);
    assert_eq!(got["rows"]["values"][0][0], "r1");
}

#[test]
fn gdal_reads_the_geojson_in_lon_lat() {
    let Some(py) = support::peer_python(&["pyogrio"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let layers = layers();
    for layer in &layers[..2] {
        let path = dir.path().join(format!("{}.geojson", layer.name));
        gis::write_geojson(&path, ZONE, layer).unwrap();
        let got = read(&py, &path);
        let l = &got[&layer.name];
        // GDAL names WGS84 lon/lat with ellipsoidal heights (3-D points) EPSG:4979.
        let crs = if layer.geometry_type.has_z() {
            "EPSG:4979"
        } else {
            "EPSG:4326"
        };
        assert_eq!(l["crs"], crs, "{}: {l}", layer.name);
        assert_eq!(l["features"], layer.features.len());
        for (i, f) in layer.features.iter().enumerate() {
            let c = &l["coords"][i];
            let (utm, lonlat): (Vec<[f64; 2]>, Vec<&Json>) = match &f.geometry {
                Geometry::Point(p) => {
                    assert!((c[2].as_f64().unwrap() - p[2]).abs() <= 5e-4, "height {c}");
                    (vec![[p[0], p[1]]], vec![c])
                }
                Geometry::Polygon(r) => {
                    // Input rings are counter-clockwise already: the order is kept.
                    (r[0].clone(), c[0].as_array().unwrap().iter().collect())
                }
                Geometry::LineString(_) => unreachable!(),
            };
            assert_eq!(utm.len(), lonlat.len());
            for (p, q) in utm.iter().zip(lonlat) {
                let (lat, lon) = from_utm(p[0], p[1], ZONE);
                assert!(
                    (q[0].as_f64().unwrap() - lon).abs() < 1e-7,
                    "lon {q} vs {lon}"
                );
                assert!(
                    (q[1].as_f64().unwrap() - lat).abs() < 1e-7,
                    "lat {q} vs {lat}"
                );
            }
        }
    }
    let got = read(&py, &dir.path().join("trees.geojson"));
    assert_eq!(got["trees"]["values"][0], serde_json::json!([0, 1, 2]));
}
