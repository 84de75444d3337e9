//! OGC GeoPackage 1.3 writer (OGC 12-128r18): an SQLite 3 file with
//! - `application_id` = 0x47504B47 (`GPKG`) and `user_version` = 10300 in the SQLite header;
//! - `gpkg_spatial_ref_sys` with the three rows every GeoPackage has (srs_id −1 undefined
//!   Cartesian, 0 undefined geographic, 4326 WGS 84) and the data's UTM CRS (srs_id = EPSG code,
//!   [`crate::utm_epsg`]) with its full OGC WKT 1 definition;
//! - `gpkg_contents`: one `features` row per layer with its bounds in UTM metres and
//!   [`LAST_CHANGE`] as `last_change`;
//! - `gpkg_geometry_columns`: column `geom` of each layer, its type, `z` = 1 for points;
//! - one table per [`Layer`]: `fid INTEGER PRIMARY KEY` (feature index + 1), `geom` holding
//!   GeoPackage binary geometry, then the fields (`INTEGER`, `DOUBLE`, `TEXT`).
//!
//! GeoPackage binary geometry (spec §2.1.3): `'G' 'P' · version 0 · flags · i32 srs_id ·
//! envelope · WKB`, where flags = `envelope code << 1 | 1` (bit 0 set: little-endian header;
//! envelope code 1 = `[min_x, max_x, min_y, max_y]`, 2 = the same plus `[min_z, max_z]`, used for
//! points with heights) and the WKB is ISO little-endian ([`crate::Geometry::wkb`]).
//!
//! Determinism: the same layers give the same bytes — statements run in a fixed order inside one
//! transaction, no wall-clock time is stored ([`LAST_CHANGE`]), and the bundled SQLite is pinned
//! by `Cargo.lock`. The file is built as a temporary file in the destination's folder (no journal
//! file beside it) and renamed over `path` once SQLite has closed it.

use std::path::Path;

use rusqlite::{Connection, params, types::Value as SqlValue};

use crate::geometry::{Geometry, Layer, Value};
use crate::{EPSG_WGS84, GisError, UtmZone, utm_epsg};

/// The SQLite `application_id` of a GeoPackage: `GPKG` in ASCII.
pub const APPLICATION_ID: u32 = 0x4750_4B47;
/// The SQLite `user_version` of GeoPackage 1.3.
pub const USER_VERSION: u32 = 10300;
/// The `last_change` of every `gpkg_contents` row: the Unix epoch, fixed so that the same input
/// gives byte-identical files (the time of a run belongs in its summary, not in its outputs).
pub const LAST_CHANGE: &str = "1970-01-01T00:00:00.000Z";

/// OGC WKT 1 of EPSG:4326 (as in the GeoPackage spec's Annex).
const WGS84_WKT: &str = concat!(
    r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,"#,
    r#"AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0,"#,
    r#"AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],"#,
    r#"AXIS["Latitude",NORTH],AXIS["Longitude",EAST],AUTHORITY["EPSG","4326"]]"#
);

/// The name EPSG gives a UTM zone's CRS, e.g. `WGS 84 / UTM zone 31N`.
pub fn utm_crs_name(zone: UtmZone) -> String {
    format!("WGS 84 / UTM zone {zone}")
}

/// The OGC WKT 1 definition of a WGS84 UTM zone's CRS (EPSG 326zz / 327zz): transverse Mercator,
/// latitude of origin 0, the zone's central meridian, scale 0.9996, false easting 500 000 m,
/// false northing 0 (north) or 10 000 000 m (south), axes easting/northing in metres.
pub fn utm_wkt(zone: UtmZone) -> String {
    let false_northing = if zone.north { 0 } else { 10_000_000 };
    format!(
        concat!(
            r#"PROJCS["{name}",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,"#,
            r#"298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],"#,
            r#"PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,"#,
            r#"AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4326"]],"#,
            r#"PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",0],"#,
            r#"PARAMETER["central_meridian",{cm}],PARAMETER["scale_factor",0.9996],"#,
            r#"PARAMETER["false_easting",500000],PARAMETER["false_northing",{fn_}],"#,
            r#"UNIT["metre",1,AUTHORITY["EPSG","9001"]],AXIS["Easting",EAST],"#,
            r#"AXIS["Northing",NORTH],AUTHORITY["EPSG","{epsg}"]]"#
        ),
        name = utm_crs_name(zone),
        cm = zone.central_meridian_deg(),
        fn_ = false_northing,
        epsg = utm_epsg(zone),
    )
}

/// The GeoPackage binary geometry of `g` in CRS `srs_id` (see the module doc).
pub fn gpkg_blob(g: &Geometry, srs_id: i32) -> Vec<u8> {
    let env = g.envelope();
    let with_z = g.geometry_type().has_z();
    let code: u8 = if with_z { 2 } else { 1 };
    let mut b = Vec::with_capacity(8 + 48 + 64);
    b.extend_from_slice(b"GP");
    b.push(0); // version 1 of the spec's binary format is written as 0
    b.push((code << 1) | 1);
    b.extend_from_slice(&srs_id.to_le_bytes());
    let n = if with_z { 6 } else { 4 };
    for v in &env[..n] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&g.wkb());
    b
}

/// Writes `layers` to the GeoPackage `path` in the UTM CRS of `zone` (see the module doc).
/// Layer names must be unique (ignoring case); every layer is checked before anything is
/// written, and an error names the path, the layer and the feature.
pub fn write_geopackage(path: &Path, zone: UtmZone, layers: &[Layer]) -> Result<(), GisError> {
    for (i, l) in layers.iter().enumerate() {
        l.check().map_err(|p| GisError::Invalid {
            path: path.to_path_buf(),
            layer: l.name.clone(),
            feature: p.feature,
            expected: p.expected,
            found: p.found,
        })?;
        if layers[..i]
            .iter()
            .any(|o| o.name.eq_ignore_ascii_case(&l.name))
        {
            return Err(GisError::Invalid {
                path: path.to_path_buf(),
                layer: l.name.clone(),
                feature: None,
                expected: "unique layer names".into(),
                found: "a second layer of that name".into(),
            });
        }
    }
    let io = |source| GisError::Io {
        path: path.to_path_buf(),
        source,
    };
    let sql = |source| GisError::Sqlite {
        path: path.to_path_buf(),
        source,
    };
    let tmp = pointcloud::atomic::temp_beside(path).map_err(io)?;
    let mut conn = Connection::open(tmp.path()).map_err(sql)?;
    fill(&mut conn, zone, layers).map_err(sql)?;
    conn.close().map_err(|(_, e)| sql(e))?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

fn fill(conn: &mut Connection, zone: UtmZone, layers: &[Layer]) -> rusqlite::Result<()> {
    // No journal file beside the temporary file: it is not the destination until renamed.
    conn.pragma_update(None, "journal_mode", "MEMORY")?;
    conn.pragma_update(None, "application_id", APPLICATION_ID as i32)?;
    conn.pragma_update(None, "user_version", USER_VERSION)?;
    let tx = conn.transaction()?;
    tx.execute_batch(
        "CREATE TABLE gpkg_spatial_ref_sys (
           srs_name TEXT NOT NULL,
           srs_id INTEGER NOT NULL PRIMARY KEY,
           organization TEXT NOT NULL,
           organization_coordsys_id INTEGER NOT NULL,
           definition TEXT NOT NULL,
           description TEXT);
         CREATE TABLE gpkg_contents (
           table_name TEXT NOT NULL PRIMARY KEY,
           data_type TEXT NOT NULL,
           identifier TEXT UNIQUE,
           description TEXT DEFAULT '',
           last_change DATETIME NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')),
           min_x DOUBLE, min_y DOUBLE, max_x DOUBLE, max_y DOUBLE,
           srs_id INTEGER,
           CONSTRAINT fk_gc_r_srs_id FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys(srs_id));
         CREATE TABLE gpkg_geometry_columns (
           table_name TEXT NOT NULL,
           column_name TEXT NOT NULL,
           geometry_type_name TEXT NOT NULL,
           srs_id INTEGER NOT NULL,
           z TINYINT NOT NULL,
           m TINYINT NOT NULL,
           CONSTRAINT pk_geom_cols PRIMARY KEY (table_name, column_name),
           CONSTRAINT uk_gc_table_name UNIQUE (table_name),
           CONSTRAINT fk_gc_tn FOREIGN KEY (table_name) REFERENCES gpkg_contents(table_name),
           CONSTRAINT fk_gc_srs FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys (srs_id));",
    )?;
    let epsg = utm_epsg(zone);
    {
        let mut srs = tx.prepare(
            "INSERT INTO gpkg_spatial_ref_sys (srs_name, srs_id, organization, \
             organization_coordsys_id, definition, description) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        )?;
        srs.execute(params![
            "Undefined cartesian SRS",
            -1,
            "NONE",
            -1,
            "undefined",
            "undefined cartesian coordinate reference system"
        ])?;
        srs.execute(params![
            "Undefined geographic SRS",
            0,
            "NONE",
            0,
            "undefined",
            "undefined geographic coordinate reference system"
        ])?;
        srs.execute(params![
            "WGS 84 geodetic",
            EPSG_WGS84,
            "EPSG",
            EPSG_WGS84,
            WGS84_WKT,
            "longitude/latitude coordinates in decimal degrees on the WGS 84 spheroid"
        ])?;
        srs.execute(params![
            utm_crs_name(zone),
            epsg,
            "EPSG",
            epsg,
            utm_wkt(zone),
            format!("easting/northing in metres, UTM zone {zone} on WGS 84")
        ])?;
    }
    for layer in layers {
        write_layer(&tx, epsg, layer)?;
    }
    tx.commit()
}

fn write_layer(tx: &rusqlite::Transaction<'_>, epsg: u32, layer: &Layer) -> rusqlite::Result<()> {
    // Names are checked identifiers (Layer::check), so quoting them cannot break out.
    let cols: String = layer
        .fields
        .iter()
        .map(|f| format!(", \"{}\" {}", f.name, f.kind.sql_type()))
        .collect();
    let gtype = layer.geometry_type.ogc_name();
    tx.execute_batch(&format!(
        "CREATE TABLE \"{}\" (fid INTEGER PRIMARY KEY NOT NULL, geom {gtype}{cols});",
        layer.name
    ))?;
    let b = layer.bounds();
    tx.execute(
        "INSERT INTO gpkg_contents (table_name, data_type, identifier, description, last_change, \
         min_x, min_y, max_x, max_y, srs_id) VALUES (?1, 'features', ?1, '', ?2, ?3, ?4, ?5, ?6, ?7)",
        params![
            layer.name,
            LAST_CHANGE,
            b.map(|b| b[0]),
            b.map(|b| b[2]),
            b.map(|b| b[1]),
            b.map(|b| b[3]),
            epsg
        ],
    )?;
    tx.execute(
        "INSERT INTO gpkg_geometry_columns (table_name, column_name, geometry_type_name, srs_id, \
         z, m) VALUES (?1, 'geom', ?2, ?3, ?4, 0)",
        params![
            layer.name,
            gtype,
            epsg,
            i32::from(layer.geometry_type.has_z())
        ],
    )?;
    let names: String = layer
        .fields
        .iter()
        .map(|f| format!(", \"{}\"", f.name))
        .collect();
    let marks: String = (0..layer.fields.len())
        .map(|i| format!(", ?{}", i + 3))
        .collect();
    let mut ins = tx.prepare(&format!(
        "INSERT INTO \"{}\" (fid, geom{names}) VALUES (?1, ?2{marks})",
        layer.name
    ))?;
    for (i, feat) in layer.features.iter().enumerate() {
        let mut row: Vec<SqlValue> = Vec::with_capacity(2 + feat.values.len());
        row.push(SqlValue::Integer(i as i64 + 1));
        row.push(SqlValue::Blob(gpkg_blob(
            &feat.geometry.oriented(),
            epsg as i32,
        )));
        for (v, f) in feat.values.iter().zip(&layer.fields) {
            row.push(sql_value(&v.normalised(f.kind)));
        }
        ins.execute(rusqlite::params_from_iter(row))?;
    }
    Ok(())
}

fn sql_value(v: &Value) -> SqlValue {
    match v {
        Value::Null => SqlValue::Null,
        Value::Integer(i) => SqlValue::Integer(*i),
        Value::Real(r) => SqlValue::Real(*r),
        Value::Text(s) => SqlValue::Text(s.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Feature, Field, FieldKind, GeometryType};

    const Z31: UtmZone = UtmZone {
        zone: 31,
        north: true,
    };

    #[test]
    fn point_blob_by_hand() {
        let b = gpkg_blob(&Geometry::Point([300_000.0, 4_600_000.0, 200.5]), 32631);
        assert_eq!(&b[..4], &[b'G', b'P', 0, 0b0000_0101]);
        assert_eq!(&b[4..8], &32631i32.to_le_bytes());
        let env: Vec<f64> = b[8..56]
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(
            env,
            vec![300_000.0, 300_000.0, 4_600_000.0, 4_600_000.0, 200.5, 200.5]
        );
        assert_eq!(b[56], 1);
        assert_eq!(u32::from_le_bytes(b[57..61].try_into().unwrap()), 1001);
        assert_eq!(b.len(), 8 + 48 + 29);
    }

    #[test]
    fn polygon_blob_by_hand() {
        let ring = vec![[10.0, 20.0], [13.0, 20.0], [13.0, 24.0], [10.0, 20.0]];
        let b = gpkg_blob(&Geometry::Polygon(vec![ring]), 32719);
        assert_eq!(&b[..4], &[b'G', b'P', 0, 0b0000_0011]);
        assert_eq!(i32::from_le_bytes(b[4..8].try_into().unwrap()), 32719);
        let env: Vec<f64> = b[8..40]
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(env, vec![10.0, 13.0, 20.0, 24.0]);
        assert_eq!(&b[40..45], &[1, 3, 0, 0, 0]);
        assert_eq!(b.len(), 40 + 13 + 64);
    }

    #[test]
    fn wkt_of_a_southern_zone() {
        let w = utm_wkt(UtmZone {
            zone: 19,
            north: false,
        });
        assert!(w.starts_with(r#"PROJCS["WGS 84 / UTM zone 19S""#), "{w}");
        assert!(w.contains(r#"PARAMETER["central_meridian",-69]"#), "{w}");
        assert!(w.contains(r#"PARAMETER["false_northing",10000000]"#), "{w}");
        assert!(w.ends_with(r#"AUTHORITY["EPSG","32719"]]"#), "{w}");
        assert_eq!(w.matches('[').count(), w.matches(']').count());
    }

    fn sample() -> Vec<Layer> {
        vec![Layer {
            name: "fruit".into(),
            geometry_type: GeometryType::Point,
            fields: vec![
                Field::new("tree", FieldKind::Integer),
                Field::new("d_mm", FieldKind::Real),
            ],
            features: (0..5)
                .map(|i| Feature {
                    geometry: Geometry::Point([300_000.0 + f64::from(i), 4_615_000.0, 1.5]),
                    values: vec![
                        Value::Integer(i64::from(i)),
                        Value::Real(70.0 + f64::from(i)),
                    ],
                })
                .collect(),
        }]
    }

    #[test]
    fn header_tables_and_bytes_are_fixed() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.gpkg"), dir.path().join("b.gpkg"));
        write_geopackage(&a, Z31, &sample()).unwrap();
        write_geopackage(&b, Z31, &sample()).unwrap();
        let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(ba, bb, "same layers, same bytes");
        assert_eq!(&ba[..16], b"SQLite format 3\0");
        assert_eq!(&ba[68..72], b"GPKG"); // application_id, big-endian in the header
        assert_eq!(
            u32::from_be_bytes(ba[60..64].try_into().unwrap()),
            USER_VERSION
        );
        // Nothing but the two files is left in the folder, readable as a plain create makes them.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&a).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o644, "not the temp file's 0600");
        }
        let c = Connection::open(&a).unwrap();
        let n: i64 = c
            .query_row("SELECT count(*) FROM fruit", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 5);
        let (srs, z): (i64, i64) = c
            .query_row(
                "SELECT srs_id, z FROM gpkg_geometry_columns WHERE table_name='fruit'",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        assert_eq!((srs, z), (32631, 1));
        let (min_x, max_x, lc): (f64, f64, String) = c
            .query_row(
                "SELECT min_x, max_x, last_change FROM gpkg_contents",
                [],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .unwrap();
        assert_eq!(
            (min_x, max_x, lc.as_str()),
            (300_000.0, 300_004.0, LAST_CHANGE)
        );
        let ids: Vec<i64> = c
            .prepare("SELECT srs_id FROM gpkg_spatial_ref_sys ORDER BY srs_id")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(ids, vec![-1, 0, 4326, 32631]);
    }

    #[test]
    fn errors_name_the_path_and_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.gpkg");
        let mut l = sample();
        l[0].features[3].values.pop();
        let e = write_geopackage(&p, Z31, &l).unwrap_err().to_string();
        assert!(
            e.contains("bad.gpkg") && e.contains("feature 3") && e.contains("fruit"),
            "{e}"
        );
        assert!(!p.exists());
        let twice = [sample(), sample()].concat();
        let e = write_geopackage(&p, Z31, &twice).unwrap_err().to_string();
        assert!(e.contains("unique layer names"), "{e}");
        let e = write_geopackage(&dir.path().join("no/such/dir/x.gpkg"), Z31, &sample())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no/such/dir/x.gpkg"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
