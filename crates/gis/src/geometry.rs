//! The data model both writers take — layers of features with typed attributes — its checks,
//! and the ISO well-known binary (WKB) of a geometry.
//!
//! Coordinates are absolute UTM metres (E, N; a point also carries its height h, metres above
//! the ellipsoid or whatever vertical datum the pipeline used). Polygons are lists of closed
//! rings (first vertex repeated last), the first the exterior; the writers orient them as
//! RFC 7946 §3.1.6 asks (exterior counter-clockwise, holes clockwise) whatever the input order.
//!
//! WKB (OGC 06-103r4 / ISO 13249-3), always little-endian here:
//! `byte order (1) · u32 type · body`, types 1001 Point Z (x, y, z), 2 LineString
//! (`u32 n · n × (x, y)`), 3 Polygon (`u32 rings · per ring u32 n · n × (x, y)`), all f64.

/// The geometry type of a layer (one per layer, as a GeoPackage geometry column has).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometryType {
    /// 3-D points (E, N, h).
    Point,
    /// 2-D polylines (E, N).
    LineString,
    /// 2-D polygons with optional holes (E, N).
    Polygon,
}

impl GeometryType {
    /// The GeoPackage / OGC name (`POINT`, `LINESTRING`, `POLYGON`).
    pub fn ogc_name(self) -> &'static str {
        match self {
            GeometryType::Point => "POINT",
            GeometryType::LineString => "LINESTRING",
            GeometryType::Polygon => "POLYGON",
        }
    }

    /// The GeoJSON name (`Point`, `LineString`, `Polygon`).
    pub fn geojson_name(self) -> &'static str {
        match self {
            GeometryType::Point => "Point",
            GeometryType::LineString => "LineString",
            GeometryType::Polygon => "Polygon",
        }
    }

    /// Whether the geometries carry a third coordinate (only points do).
    pub fn has_z(self) -> bool {
        matches!(self, GeometryType::Point)
    }
}

/// One geometry in absolute UTM metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// A point: easting, northing, height [m].
    Point([f64; 3]),
    /// A polyline of (easting, northing) [m], at least 2 vertices.
    LineString(Vec<[f64; 2]>),
    /// Rings of (easting, northing) [m]: the first the exterior, then holes; each closed (first
    /// vertex == last) with at least 4 vertices.
    Polygon(Vec<Vec<[f64; 2]>>),
}

impl Geometry {
    /// The type of this geometry.
    pub fn geometry_type(&self) -> GeometryType {
        match self {
            Geometry::Point(_) => GeometryType::Point,
            Geometry::LineString(_) => GeometryType::LineString,
            Geometry::Polygon(_) => GeometryType::Polygon,
        }
    }

    /// The bounding box `[min_e, max_e, min_n, max_n, min_h, max_h]` [m] (heights 0 for 2-D
    /// geometries), in the GeoPackage envelope order.
    pub fn envelope(&self) -> [f64; 6] {
        let mut env = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            0.0,
        ];
        let mut add = |p: [f64; 2]| {
            env[0] = env[0].min(p[0]);
            env[1] = env[1].max(p[0]);
            env[2] = env[2].min(p[1]);
            env[3] = env[3].max(p[1]);
        };
        match self {
            Geometry::Point(p) => {
                add([p[0], p[1]]);
                env[4] = p[2];
                env[5] = p[2];
            }
            Geometry::LineString(v) => v.iter().copied().for_each(add),
            Geometry::Polygon(rings) => rings.iter().flatten().copied().for_each(add),
        }
        env
    }

    /// This geometry with polygon rings oriented as RFC 7946 asks: the exterior
    /// counter-clockwise (positive shoelace area in E/N), holes clockwise. Other geometries are
    /// returned unchanged.
    pub fn oriented(&self) -> Geometry {
        match self {
            Geometry::Polygon(rings) => Geometry::Polygon(
                rings
                    .iter()
                    .enumerate()
                    .map(|(i, ring)| {
                        let ccw = signed_area(ring) >= 0.0;
                        let want_ccw = i == 0;
                        let mut r = ring.clone();
                        if ccw != want_ccw {
                            r.reverse();
                        }
                        r
                    })
                    .collect(),
            ),
            g => g.clone(),
        }
    }

    /// The ISO WKB of this geometry, little-endian (see the module doc).
    pub fn wkb(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.push(1u8); // little-endian (NDR)
        match self {
            Geometry::Point(p) => {
                b.extend_from_slice(&WKB_POINT_Z.to_le_bytes());
                for v in p {
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
            Geometry::LineString(v) => {
                b.extend_from_slice(&WKB_LINESTRING.to_le_bytes());
                put_points(&mut b, v);
            }
            Geometry::Polygon(rings) => {
                b.extend_from_slice(&WKB_POLYGON.to_le_bytes());
                b.extend_from_slice(&(rings.len() as u32).to_le_bytes());
                for r in rings {
                    put_points(&mut b, r);
                }
            }
        }
        b
    }
}

/// ISO WKB type code of a Point Z (1000 + 1).
pub const WKB_POINT_Z: u32 = 1001;
/// WKB type code of a 2-D LineString.
pub const WKB_LINESTRING: u32 = 2;
/// WKB type code of a 2-D Polygon.
pub const WKB_POLYGON: u32 = 3;

fn put_points(b: &mut Vec<u8>, v: &[[f64; 2]]) {
    b.extend_from_slice(&(v.len() as u32).to_le_bytes());
    for p in v {
        b.extend_from_slice(&p[0].to_le_bytes());
        b.extend_from_slice(&p[1].to_le_bytes());
    }
}

/// The shoelace area of a ring [m²], positive when counter-clockwise (E right, N up).
pub fn signed_area(ring: &[[f64; 2]]) -> f64 {
    if ring.len() < 3 {
        return 0.0;
    }
    // Relative to the first vertex: UTM coordinates are ~10⁶ m, their products lose digits.
    let o = ring[0];
    let mut s = 0.0;
    for w in ring.windows(2) {
        let (a, b) = (
            (w[0][0] - o[0], w[0][1] - o[1]),
            (w[1][0] - o[0], w[1][1] - o[1]),
        );
        s += a.0 * b.1 - b.0 * a.1;
    }
    0.5 * s
}

/// The type of an attribute column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// 64-bit signed integer (GeoPackage `INTEGER`).
    Integer,
    /// 64-bit float (GeoPackage `DOUBLE`).
    Real,
    /// UTF-8 text (GeoPackage `TEXT`).
    Text,
}

impl FieldKind {
    /// The GeoPackage column type.
    pub fn sql_type(self) -> &'static str {
        match self {
            FieldKind::Integer => "INTEGER",
            FieldKind::Real => "DOUBLE",
            FieldKind::Text => "TEXT",
        }
    }
}

/// An attribute column: a name (ASCII letters, digits and `_`, not starting with a digit, not
/// `fid` or `geom`) and a type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Column name.
    pub name: String,
    /// Column type.
    pub kind: FieldKind,
}

impl Field {
    /// A field of `kind` called `name`.
    pub fn new(name: &str, kind: FieldKind) -> Self {
        Field {
            name: name.into(),
            kind,
        }
    }
}

/// One attribute value. A non-finite [`Value::Real`] is written as null (SQL `NULL`, JSON
/// `null`), and an [`Value::Integer`] is accepted in a [`FieldKind::Real`] column.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// No value.
    Null,
    /// An integer.
    Integer(i64),
    /// A float.
    Real(f64),
    /// Text.
    Text(String),
}

impl Value {
    /// The value as written: non-finite reals become [`Value::Null`], integers in a real column
    /// become reals.
    pub(crate) fn normalised(&self, kind: FieldKind) -> Value {
        match (self, kind) {
            (Value::Real(v), _) if !v.is_finite() => Value::Null,
            (Value::Integer(i), FieldKind::Real) => Value::Real(*i as f64),
            (v, _) => v.clone(),
        }
    }

    fn fits(&self, kind: FieldKind) -> bool {
        matches!(
            (self, kind),
            (Value::Null, _)
                | (Value::Integer(_), FieldKind::Integer | FieldKind::Real)
                | (Value::Real(_), FieldKind::Real)
                | (Value::Text(_), FieldKind::Text)
        )
    }

    fn describe(&self) -> String {
        match self {
            Value::Null => "null".into(),
            Value::Integer(i) => format!("integer {i}"),
            Value::Real(v) => format!("real {v}"),
            Value::Text(s) => format!("text {s:?}"),
        }
    }
}

/// One feature: a geometry and one value per field of its layer, in field order.
#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    /// The geometry, of the layer's type.
    pub geometry: Geometry,
    /// One value per field of the layer.
    pub values: Vec<Value>,
}

/// A named set of features of one geometry type with the same fields: one GeoPackage table, or
/// one GeoJSON file.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Table name (ASCII letters, digits and `_`, not starting with a digit, `gpkg_` or
    /// `sqlite_`).
    pub name: String,
    /// The type of every geometry.
    pub geometry_type: GeometryType,
    /// The attribute columns.
    pub fields: Vec<Field>,
    /// The features, written in this order (GeoPackage `fid` = index + 1).
    pub features: Vec<Feature>,
}

/// What is wrong with a layer, before the file name is attached.
pub(crate) struct Problem {
    pub feature: Option<usize>,
    pub expected: String,
    pub found: String,
}

fn problem(
    feature: Option<usize>,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> Problem {
    Problem {
        feature,
        expected: expected.into(),
        found: found.into(),
    }
}

/// Whether `s` is a plain identifier: ASCII letters, digits, `_`, not starting with a digit.
pub(crate) fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Layer {
    /// An empty layer called `name` with `fields`.
    pub fn new(name: &str, geometry_type: GeometryType, fields: Vec<Field>) -> Self {
        Layer {
            name: name.into(),
            geometry_type,
            fields,
            features: Vec::new(),
        }
    }

    /// Appends a feature (checked when the layer is written).
    pub fn push(&mut self, geometry: Geometry, values: Vec<Value>) {
        self.features.push(Feature { geometry, values });
    }

    /// Checks names, value types and geometries (see [`Layer`], [`Field`], [`Geometry`]).
    pub(crate) fn check(&self) -> Result<(), Problem> {
        let low = self.name.to_ascii_lowercase();
        if !is_identifier(&self.name) || low.starts_with("gpkg_") || low.starts_with("sqlite_") {
            return Err(problem(
                None,
                "a layer name of ASCII letters, digits and _ (not starting with a digit, gpkg_ or sqlite_)",
                format!("{:?}", self.name),
            ));
        }
        let mut seen: Vec<String> = vec!["fid".into(), "geom".into()];
        for f in &self.fields {
            let l = f.name.to_ascii_lowercase();
            if !is_identifier(&f.name) || seen.contains(&l) {
                return Err(problem(
                    None,
                    "unique field names of ASCII letters, digits and _ (not fid or geom)",
                    format!("field {:?}", f.name),
                ));
            }
            seen.push(l);
        }
        for (i, feat) in self.features.iter().enumerate() {
            if feat.values.len() != self.fields.len() {
                return Err(problem(
                    Some(i),
                    format!("{} values (one per field)", self.fields.len()),
                    format!("{}", feat.values.len()),
                ));
            }
            for (v, f) in feat.values.iter().zip(&self.fields) {
                if !v.fits(f.kind) {
                    return Err(problem(
                        Some(i),
                        format!("a {:?} value or null in field {:?}", f.kind, f.name),
                        v.describe(),
                    ));
                }
            }
            check_geometry(&feat.geometry, self.geometry_type)
                .map_err(|(e, f)| problem(Some(i), e, f))?;
        }
        Ok(())
    }

    /// The bounding box of all features `[min_e, max_e, min_n, max_n]`, `None` when empty.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let mut b: Option<[f64; 4]> = None;
        for f in &self.features {
            let e = f.geometry.envelope();
            b = Some(match b {
                None => [e[0], e[1], e[2], e[3]],
                Some(b) => [
                    b[0].min(e[0]),
                    b[1].max(e[1]),
                    b[2].min(e[2]),
                    b[3].max(e[3]),
                ],
            });
        }
        b
    }
}

fn check_geometry(g: &Geometry, want: GeometryType) -> Result<(), (String, String)> {
    if g.geometry_type() != want {
        return Err((
            format!("a {} geometry", want.geojson_name()),
            g.geometry_type().geojson_name().to_string(),
        ));
    }
    let finite = |p: &[f64]| p.iter().all(|v| v.is_finite());
    match g {
        Geometry::Point(p) => {
            if !finite(p) {
                return Err(("finite coordinates".into(), format!("{p:?}")));
            }
        }
        Geometry::LineString(v) => {
            if v.len() < 2 {
                return Err((
                    "a line string of at least 2 vertices".into(),
                    format!("{}", v.len()),
                ));
            }
            if let Some(p) = v.iter().find(|p| !finite(&p[..])) {
                return Err(("finite coordinates".into(), format!("{p:?}")));
            }
        }
        Geometry::Polygon(rings) => {
            if rings.is_empty() {
                return Err(("a polygon with an exterior ring".into(), "no ring".into()));
            }
            for (r, ring) in rings.iter().enumerate() {
                if let Some(p) = ring.iter().find(|p| !finite(&p[..])) {
                    return Err(("finite coordinates".into(), format!("ring {r}: {p:?}")));
                }
                if ring.len() < 4 || ring.first() != ring.last() {
                    return Err((
                        "closed rings (first vertex == last) of at least 4 vertices".into(),
                        format!(
                            "ring {r} of {} vertices from {:?} to {:?}",
                            ring.len(),
                            ring.first(),
                            ring.last()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn point_z_wkb_by_hand() {
        let b = Geometry::Point([300_000.5, 4_600_000.25, 210.0]).wkb();
        assert_eq!(b.len(), 1 + 4 + 24);
        assert_eq!(b[0], 1);
        assert_eq!(&b[1..5], &[0xE9, 0x03, 0, 0]); // 1001
        assert_eq!(f64s(&b[5..]), vec![300_000.5, 4_600_000.25, 210.0]);
    }

    #[test]
    fn polygon_wkb_by_hand() {
        let ring = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 0.0]];
        let b = Geometry::Polygon(vec![ring]).wkb();
        assert_eq!(b.len(), 1 + 4 + 4 + 4 + 4 * 16);
        assert_eq!(&b[..13], &[1, 3, 0, 0, 0, 1, 0, 0, 0, 4, 0, 0, 0]);
        assert_eq!(f64s(&b[13..]), vec![0.0, 0.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0]);
        let l = Geometry::LineString(vec![[1.0, 2.0], [3.0, 4.0]]).wkb();
        assert_eq!(&l[..9], &[1, 2, 0, 0, 0, 2, 0, 0, 0]);
        assert_eq!(f64s(&l[9..]), vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn rings_are_oriented_exterior_ccw_holes_cw() {
        let cw = vec![[0.0, 0.0], [0.0, 4.0], [4.0, 4.0], [4.0, 0.0], [0.0, 0.0]];
        let ccw_hole = vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 1.0]];
        assert!(signed_area(&cw) < 0.0);
        assert_eq!(signed_area(&cw), -16.0);
        let Geometry::Polygon(r) = Geometry::Polygon(vec![cw, ccw_hole]).oriented() else {
            unreachable!()
        };
        assert!(signed_area(&r[0]) > 0.0);
        assert!(signed_area(&r[1]) < 0.0);
        assert_eq!(r[0].first(), r[0].last());
    }

    #[test]
    fn envelope_and_bounds() {
        let g = Geometry::LineString(vec![[5.0, -1.0], [2.0, 3.0], [4.0, 7.0]]);
        assert_eq!(g.envelope(), [2.0, 5.0, -1.0, 7.0, 0.0, 0.0]);
        let p = Geometry::Point([1.0, 2.0, 3.0]);
        assert_eq!(p.envelope(), [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
    }

    fn layer(features: Vec<Feature>) -> Layer {
        let mut l = Layer::new(
            "trees",
            GeometryType::Polygon,
            vec![
                Field::new("row", FieldKind::Text),
                Field::new("kg", FieldKind::Real),
            ],
        );
        for f in features {
            l.push(f.geometry, f.values);
        }
        l
    }

    #[test]
    fn checks_name_what_is_wrong() {
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]];
        let ok = Feature {
            geometry: Geometry::Polygon(vec![sq.clone()]),
            values: vec![Value::Text("r1".into()), Value::Integer(3)],
        };
        assert!(layer(vec![ok.clone()]).check().is_ok());
        let open = Feature {
            geometry: Geometry::Polygon(vec![sq[..3].to_vec()]),
            ..ok.clone()
        };
        let p = layer(vec![ok.clone(), open]).check().unwrap_err();
        assert_eq!(p.feature, Some(1));
        assert!(p.expected.contains("closed rings"), "{}", p.expected);
        let wrong = Feature {
            values: vec![Value::Real(1.0), Value::Null],
            ..ok.clone()
        };
        let p = layer(vec![wrong]).check().unwrap_err();
        assert!(
            p.expected.contains("Text") && p.found.contains("real 1"),
            "{} {}",
            p.expected,
            p.found
        );
        let short = Feature {
            values: vec![],
            ..ok.clone()
        };
        assert!(
            layer(vec![short])
                .check()
                .unwrap_err()
                .expected
                .contains("2 values")
        );
        let pt = Feature {
            geometry: Geometry::Point([0.0, 0.0, f64::NAN]),
            ..ok.clone()
        };
        assert!(
            layer(vec![pt])
                .check()
                .unwrap_err()
                .expected
                .contains("Polygon")
        );
        let mut l = layer(vec![]);
        l.name = "gpkg_x".into();
        assert!(l.check().is_err());
        let mut l = layer(vec![]);
        l.fields.push(Field::new("FID", FieldKind::Integer));
        assert!(l.check().unwrap_err().found.contains("FID"));
        let mut l = layer(vec![]);
        l.fields[0].name = "a\"b".into();
        assert!(l.check().is_err());
    }
}
