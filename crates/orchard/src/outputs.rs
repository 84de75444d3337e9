//! The orchard's files (written by the orchard step, copied to `OUT/`):
//!
//! - `trees.csv` — one line per tree, with a header row:
//!   `row,tree,name,detections,predicted_yield,mean_diameter_mm,mass_kg_detected,
//!   mass_kg_count_corrected,canopy_height_m,canopy_width_m,canopy_area_m2,field_count,
//!   gt_fruits,points,s_start_m,s_end_m`. Empty cells: not computed.
//!   - `detections`: fruit counted by the detector in the tree (Σ `k`);
//!   - `predicted_yield`: the leave-one-tree-out yield model's count for the tree (held out of its
//!     own fit; empty without a model, e.g. below `[yield] min_trees` trees with field counts);
//!   - `mean_diameter_mm`: mean fitted sphere diameter of its sized fruit;
//!   - **`mass_kg_detected`**: Σ of the masses of the fruit that were *seen and sized*
//!     (`cluster::mass`: density · shape factor · πd³/6 per fruit) — a lower bound;
//!   - **`mass_kg_count_corrected`**: the mean sized-fruit mass × `predicted_yield` — every fruit
//!     on the tree, seen or not (empty without a yield model);
//!   - `canopy_height_m`: top of the canopy above the ground; `canopy_width_m`: mean cross-row
//!     width of its 0.1 m slices; `canopy_area_m2`: area of its footprint (the `trees` polygon);
//!   - `field_count`, `gt_fruits`: the manifest's field count and annotated fruit in the tree.
//! - `orchard.json` — the orchard's totals, rows, yield model and notes ([`OrchardJson`]).
//! - `orchard.gpkg`, `fruit.geojson`, `trees.geojson`, `report.html` — the map ([`write_map`]).

use crate::error::Result;
use cluster::mass::TreeMass;
use pointcloud::utm::UtmZone;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The orchard's files, in the order they are written.
pub const FILES: [&str; 6] = [
    "trees.csv",
    "orchard.json",
    "orchard.gpkg",
    "fruit.geojson",
    "trees.geojson",
    "report.html",
];

/// The header of `trees.csv`.
pub const TREES_CSV_HEADER: &str = "row,tree,name,detections,predicted_yield,mean_diameter_mm,\
mass_kg_detected,mass_kg_count_corrected,canopy_height_m,canopy_width_m,canopy_area_m2,\
field_count,gt_fruits,points,s_start_m,s_end_m";

/// One tree.
#[derive(Debug, Clone)]
pub struct TreeRecord {
    /// Row id.
    pub row: String,
    /// Tree number in the row (1 = first along the row axis).
    pub tree: u32,
    /// Name (the field counts' name, or `Tree##`).
    pub name: String,
    /// Along-row span [m].
    pub s_m: [f64; 2],
    /// Points of its cloud.
    pub points: u64,
    /// Fruit detected (Σ k).
    pub detections: u64,
    /// Detections with a sphere fit and a mass.
    pub sized: usize,
    /// Σ of their diameters [m].
    pub diameter_sum_m: f64,
    /// Every detection's mass [g] (`None`: not sized).
    pub masses_g: Vec<Option<f64>>,
    /// Field count.
    pub field_count: Option<u32>,
    /// Annotated fruit.
    pub gt_fruits: Option<u32>,
    /// Yield model's count.
    pub predicted: Option<f64>,
    /// Mass.
    pub mass: Option<TreeMass>,
    /// Canopy top above the ground [m].
    pub canopy_height_m: Option<f64>,
    /// Canopy width [m].
    pub canopy_width_m: Option<f64>,
    /// Footprint area [m²].
    pub canopy_area_m2: Option<f64>,
    /// Footprint, or the row segment without a canopy (E, N), closed.
    pub polygon: Vec<[f64; 2]>,
}

impl TreeRecord {
    /// Mean fitted diameter of the sized fruit [mm].
    pub fn mean_diameter_mm(&self) -> Option<f64> {
        (self.sized > 0).then(|| 1000.0 * self.diameter_sum_m / self.sized as f64)
    }
    /// Σ mass of the sized fruit [kg] (`None` when none was sized).
    pub fn mass_kg_detected(&self) -> Option<f64> {
        self.mass.filter(|m| m.weighed > 0).map(|m| m.sum_kg)
    }
    /// Count-corrected mass [kg].
    pub fn mass_kg_count_corrected(&self) -> Option<f64> {
        self.mass.and_then(|m| m.count_corrected_kg)
    }
}

/// One fruit.
#[derive(Debug, Clone)]
pub struct FruitRecord {
    /// Row id.
    pub row: String,
    /// Tree number (`None`: outside every tree's span).
    pub tree: Option<u32>,
    /// Detection id in the row.
    pub id: u32,
    /// Centroid (E, N, h) [m].
    pub position: [f64; 3],
    /// Passes that saw it (labels, comma-separated).
    pub passes: String,
    /// Fitted diameter [mm].
    pub diameter_mm: Option<f64>,
    /// Mass [g].
    pub mass_g: Option<f64>,
    /// Detection score.
    pub score: f64,
    /// Fruits in the detection.
    pub k: u32,
}

/// One row.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RowRecord {
    /// Id.
    pub id: String,
    /// Trees.
    pub trees: usize,
    /// Points of its cloud.
    pub points: u64,
    /// Fruit detected (Σ k).
    pub detections: u64,
    /// Passes.
    pub passes: usize,
    /// Its centre line (E, N), first to last boundary.
    pub line: Vec<[f64; 2]>,
}

/// Everything the orchard's files show.
#[derive(Debug, Clone)]
pub struct OrchardData {
    /// Name.
    pub name: String,
    /// UTM zone of every row.
    pub zone: UtmZone,
    /// Rows.
    pub rows: Vec<RowRecord>,
    /// Trees, rows in manifest order.
    pub trees: Vec<TreeRecord>,
    /// Fruit, rows in manifest order.
    pub fruit: Vec<FruitRecord>,
    /// Yield RMSE (fraction).
    pub yield_rmse: Option<f64>,
    /// Why no yield model.
    pub yield_no_model: Option<String>,
    /// Notes.
    pub notes: Vec<String>,
}

/// `orchard.json`: the orchard's results (no timings: the same inputs give the same bytes; a
/// run's steps and times are in `run.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OrchardJson {
    /// Name.
    pub name: String,
    /// EPSG code of the UTM zone (326zz north, 327zz south).
    pub epsg: u32,
    /// Rows.
    pub rows: Vec<RowRecord>,
    /// Trees.
    pub trees: usize,
    /// Fruit detected (Σ k).
    pub detections: u64,
    /// Σ `mass_kg_detected` over the trees.
    pub mass_kg_detected: f64,
    /// Σ `mass_kg_count_corrected` (`None` without a yield model).
    pub mass_kg_count_corrected: Option<f64>,
    /// Leave-one-out yield RMSE (fraction).
    pub yield_rmse: Option<f64>,
    /// Why there is no yield model.
    pub yield_no_model: Option<String>,
    /// Notes.
    pub notes: Vec<String>,
}

fn cell(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| format!("{x:.decimals$}")).unwrap_or_default()
}

/// `trees.csv` (see the module docs).
pub fn trees_csv(trees: &[TreeRecord]) -> String {
    let mut s = String::from(TREES_CSV_HEADER);
    s.push('\n');
    for t in trees {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3}",
            t.row,
            t.tree,
            t.name,
            t.detections,
            cell(t.predicted, 1),
            cell(t.mean_diameter_mm(), 1),
            cell(t.mass_kg_detected(), 3),
            cell(t.mass_kg_count_corrected(), 3),
            cell(t.canopy_height_m, 3),
            cell(t.canopy_width_m, 3),
            cell(t.canopy_area_m2, 3),
            t.field_count.map(|c| c.to_string()).unwrap_or_default(),
            t.gt_fruits.map(|c| c.to_string()).unwrap_or_default(),
            t.points,
            t.s_m[0],
            t.s_m[1],
        );
    }
    s
}

/// The orchard's summary.
pub fn orchard_json(d: &OrchardData) -> OrchardJson {
    let corrected: Vec<f64> = d
        .trees
        .iter()
        .filter_map(TreeRecord::mass_kg_count_corrected)
        .collect();
    OrchardJson {
        name: d.name.clone(),
        epsg: gis::utm_epsg(d.zone),
        rows: d.rows.clone(),
        trees: d.trees.len(),
        detections: d.rows.iter().map(|r| r.detections).sum(),
        mass_kg_detected: d
            .trees
            .iter()
            .filter_map(TreeRecord::mass_kg_detected)
            .sum(),
        mass_kg_count_corrected: (!corrected.is_empty()).then(|| corrected.iter().sum()),
        yield_rmse: d.yield_rmse,
        yield_no_model: d.yield_no_model.clone(),
        notes: d.notes.clone(),
    }
}

/// Writes every file of [`FILES`] into `dir`.
pub fn write_all(dir: &Path, d: &OrchardData) -> Result<()> {
    pointcloud::atomic::write_bytes(dir.join("trees.csv"), trees_csv(&d.trees).as_bytes())?;
    let j = serde_json::to_string_pretty(&orchard_json(d)).expect("plain data");
    pointcloud::atomic::write_bytes(dir.join("orchard.json"), format!("{j}\n").as_bytes())?;
    write_map(dir, d)
}

/// The map files: `orchard.gpkg` (layers `fruit`, `trees`, `rows` in the rows' UTM CRS),
/// `fruit.geojson`, `trees.geojson` (WGS84 lon/lat) and `report.html` (the orchard map).
pub fn write_map(dir: &Path, d: &OrchardData) -> Result<()> {
    use gis::{Feature, Field, FieldKind, Geometry, GeometryType, Layer, Value};
    let real = |v: Option<f64>| v.map_or(Value::Null, Value::Real);
    let int = |v: Option<i64>| v.map_or(Value::Null, Value::Integer);
    let field = |name: &str, kind: FieldKind| Field::new(name, kind);
    let fruit = Layer {
        name: "fruit".into(),
        geometry_type: GeometryType::Point,
        fields: vec![
            field("row", FieldKind::Text),
            field("tree", FieldKind::Integer),
            field("detection", FieldKind::Integer),
            field("passes", FieldKind::Text),
            field("diameter_mm", FieldKind::Real),
            field("mass_g", FieldKind::Real),
            field("score", FieldKind::Real),
            field("k", FieldKind::Integer),
        ],
        features: d
            .fruit
            .iter()
            .map(|f| Feature {
                geometry: Geometry::Point(f.position),
                values: vec![
                    Value::Text(f.row.clone()),
                    int(f.tree.map(i64::from)),
                    Value::Integer(i64::from(f.id)),
                    Value::Text(f.passes.clone()),
                    real(f.diameter_mm),
                    real(f.mass_g),
                    Value::Real(f.score),
                    Value::Integer(i64::from(f.k)),
                ],
            })
            .collect(),
    };
    let trees = Layer {
        name: "trees".into(),
        geometry_type: GeometryType::Polygon,
        fields: vec![
            field("row", FieldKind::Text),
            field("tree", FieldKind::Integer),
            field("name", FieldKind::Text),
            field("detections", FieldKind::Integer),
            field("predicted_yield", FieldKind::Real),
            field("mean_diameter_mm", FieldKind::Real),
            field("mass_kg_detected", FieldKind::Real),
            field("mass_kg_count_corrected", FieldKind::Real),
            field("canopy_height_m", FieldKind::Real),
            field("canopy_width_m", FieldKind::Real),
            field("canopy_area_m2", FieldKind::Real),
            field("field_count", FieldKind::Integer),
            field("gt_fruits", FieldKind::Integer),
        ],
        features: d
            .trees
            .iter()
            .map(|t| Feature {
                geometry: Geometry::Polygon(vec![t.polygon.clone()]),
                values: vec![
                    Value::Text(t.row.clone()),
                    Value::Integer(i64::from(t.tree)),
                    Value::Text(t.name.clone()),
                    Value::Integer(t.detections as i64),
                    real(t.predicted),
                    real(t.mean_diameter_mm()),
                    real(t.mass_kg_detected()),
                    real(t.mass_kg_count_corrected()),
                    real(t.canopy_height_m),
                    real(t.canopy_width_m),
                    real(t.canopy_area_m2),
                    int(t.field_count.map(i64::from)),
                    int(t.gt_fruits.map(i64::from)),
                ],
            })
            .collect(),
    };
    let rows = Layer {
        name: "rows".into(),
        geometry_type: GeometryType::LineString,
        fields: vec![
            field("row", FieldKind::Text),
            field("trees", FieldKind::Integer),
            field("passes", FieldKind::Integer),
            field("points", FieldKind::Integer),
            field("detections", FieldKind::Integer),
            field("mass_kg_detected", FieldKind::Real),
        ],
        features: d
            .rows
            .iter()
            .filter(|r| r.line.len() >= 2)
            .map(|r| Feature {
                geometry: Geometry::LineString(r.line.clone()),
                values: vec![
                    Value::Text(r.id.clone()),
                    Value::Integer(r.trees as i64),
                    Value::Integer(r.passes as i64),
                    Value::Integer(r.points as i64),
                    Value::Integer(r.detections as i64),
                    Value::Real(
                        d.trees
                            .iter()
                            .filter(|t| t.row == r.id)
                            .filter_map(TreeRecord::mass_kg_detected)
                            .sum(),
                    ),
                ],
            })
            .collect(),
    };
    gis::write_geojson(&dir.join("fruit.geojson"), d.zone, &fruit)?;
    gis::write_geojson(&dir.join("trees.geojson"), d.zone, &trees)?;
    gis::write_geopackage(&dir.join("orchard.gpkg"), d.zone, &[fruit, trees, rows])?;
    write_report(dir, d)
}

/// `report.html`: the orchard map (trees coloured by count and by mass, fruit as dots, hover for
/// values; `report::map`), the summary cards and the per-tree table.
fn write_report(dir: &Path, d: &OrchardData) -> Result<()> {
    use report::map::{MapTree, OrchardReport, orchard_report_html};
    let j = orchard_json(d);
    let kg = |v: Option<f64>| {
        v.map(|x| format!("{x:.2} kg"))
            .unwrap_or_else(|| "—".into())
    };
    let cards = vec![
        ("rows".to_string(), d.rows.len().to_string()),
        ("trees".to_string(), d.trees.len().to_string()),
        ("fruit detected".to_string(), j.detections.to_string()),
        ("mass detected".to_string(), kg(Some(j.mass_kg_detected))),
        (
            "mass count-corrected".to_string(),
            kg(j.mass_kg_count_corrected),
        ),
        (
            "yield model".to_string(),
            match j.yield_rmse {
                Some(r) => format!("LOO RMSE {:.1} %", 100.0 * r),
                None => "none (see notes)".to_string(),
            },
        ),
    ];
    let header: Vec<String> = TREES_CSV_HEADER.split(',').map(str::to_string).collect();
    let csv = trees_csv(&d.trees);
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let mut notes = vec![
        "mass_kg_detected: Σ of the masses of the fruit seen and sized (density · shape factor · \
         πd³/6 per fruit, cluster::mass) — a lower bound. mass_kg_count_corrected: their mean \
         mass × the yield model's predicted count (every fruit on the tree, seen or not)."
            .to_string(),
        "The map colours by mass_kg_count_corrected where there is a yield model, by \
         mass_kg_detected otherwise."
            .to_string(),
    ];
    notes.extend(d.notes.iter().cloned());
    let r = OrchardReport {
        title: d.name.clone(),
        subtitle: format!(
            "fruitcloud orchard {} — UTM EPSG:{}",
            env!("CARGO_PKG_VERSION"),
            j.epsg
        ),
        cards,
        trees: d
            .trees
            .iter()
            .map(|t| MapTree {
                row: t.row.clone(),
                tree: t.tree,
                polygon: t.polygon.clone(),
                detections: u32::try_from(t.detections).unwrap_or(u32::MAX),
                predicted: t.predicted,
                mass_kg: t.mass_kg_count_corrected().or(t.mass_kg_detected()),
            })
            .collect(),
        fruit: d
            .fruit
            .iter()
            .map(|f| [f.position[0], f.position[1]])
            .collect(),
        table_header: header,
        table_rows: rows,
        notes,
    };
    pointcloud::atomic::write_bytes(dir.join("report.html"), orchard_report_html(&r).as_bytes())?;
    Ok(())
}
