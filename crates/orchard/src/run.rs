//! The runner: every row's steps, then the orchard's tables and maps.
//!
//! Per row (rows in parallel, one thread each; each step's own work is parallel inside the
//! libraries, on rayon's pool):
//! 1. **georef** — every pass streamed from its capture (`georef::stream`, [`CaptureSource`]),
//!    georeferenced with its track and merged on the first pass's origin (pass ids 0, 1, … in
//!    manifest order), and cut into trees (trunks found, or the boundaries file): `row.las`,
//!    `Tree##_row.las`, `georef.json` (the row axis, each tree's along-row span).
//! 2. **detect** (after georef) — `cluster::stream` over `row.las` (only the points above the
//!    reflectance threshold are held) with the manifest's detection configuration (the transfer
//!    preset by default), sphere fits and per-fruit mass (`cluster::mass`): `fruit.json`.
//! 3. **canopy** (after georef, beside detect) — `cluster::canopy` on each tree's file along the
//!    row axis: height, width, footprint: `canopy.json`.
//!
//! Then the **orchard** step: fruit to trees (the span along the row axis that holds the fruit's
//! centre), field counts and annotations per tree, one leave-one-tree-out yield model over every
//! tree of the orchard with a field count (`cluster::yield_model`, its `[yield] min_trees` rule),
//! per-tree mass (`cluster::mass::tree_mass`), and the files of [`crate::outputs`].
//!
//! Every step is resumable ([`crate::steps`]). The outputs do not depend on the thread count:
//! each row's steps are deterministic and the orchard step reads the rows in manifest order.
//!
//! The rows are independent [`Job`]s: [`run()`] is [`plan`] (one job per row), [`run_job`] for
//! every job (rows in parallel) and [`finish`] (the orchard step and the files in `OUT/`). The
//! Dask runner (`python -m fruitcloud.distributed orchard`) calls the same three through the
//! Python bindings, one Dask task per job, so its files are the CLI's, byte for byte. The files
//! in `OUT/` and the step folders carry no time; only `run.json` does (`seconds` of every step
//! and of the run), beside the `reused` flags of this run.

use crate::capture::CaptureSource;
use crate::error::{Error, Result};
use crate::manifest::{Manifest, Row, Trees};
use crate::outputs::{self, FruitRecord, OrchardData, RowRecord, TreeRecord};
use crate::steps::{KeyInputs, StepDone, Store};
use georef::split::RowAxis;
use georef::{BlockSource, Georeferencer, StreamOptions, TreeSplit};
use pointcloud::utm::UtmZone;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A step started, reused or finished (for progress bars).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// The step's key is being computed or its work is under way.
    Started,
    /// A complete step of the same key was found: no work.
    Reused,
    /// The step ran.
    Done,
}

/// Step names, in order within a row (the orchard step comes after every row).
pub const ROW_STEPS: [&str; 3] = ["georef", "detect", "canopy"];
/// The orchard-level step, filed under `steps/_orchard/`.
pub const ORCHARD_STEP: &str = "orchard";
/// Group name of the orchard step.
pub const ORCHARD_GROUP: &str = "_orchard";

/// A progress callback: `(row id or "_orchard", step, event)`.
pub type Progress<'a> = dyn Fn(&str, &str, Event) + Sync + 'a;

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Redo every step.
    pub force: bool,
    /// Called as steps start and end: `(row id or "_orchard", step, event)`.
    pub progress: Option<&'a Progress<'a>>,
}

/// One step of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Row id, or `_orchard`.
    pub row: String,
    /// Step name.
    pub step: String,
    /// Its key.
    pub key: String,
    /// Reused from an earlier run.
    pub reused: bool,
    /// Wall time [s] (hashing included).
    pub seconds: f64,
}

/// What a run did (the `--json` summary of `fruitcloud orchard`, also `OUT/run.json`).
#[derive(Debug, Clone, Serialize)]
pub struct OrchardSummary {
    /// The manifest.
    pub manifest: PathBuf,
    /// The output folder.
    pub out_dir: PathBuf,
    /// The orchard's name.
    pub name: String,
    /// Rows.
    pub rows: usize,
    /// Trees.
    pub trees: usize,
    /// Detections (fruit counted, `k` summed).
    pub detections: u64,
    /// Σ per-tree mass of the detected, sized fruit [kg].
    pub mass_kg_detected: f64,
    /// Σ per-tree count-corrected mass [kg] (`None` without a yield model).
    pub mass_kg_count_corrected: Option<f64>,
    /// Leave-one-out yield RMSE (fraction), with a model.
    pub yield_rmse: Option<f64>,
    /// Why there is no yield model.
    pub yield_no_model: Option<String>,
    /// Steps that ran.
    pub steps_run: usize,
    /// Steps reused.
    pub steps_reused: usize,
    /// Every step, rows in manifest order.
    pub steps: Vec<StepRecord>,
    /// Wall time of the run [s].
    pub seconds: f64,
    /// The orchard's files in the output folder.
    pub files: Vec<String>,
    /// What could not be computed, and why; "nothing changed" when every step was reused.
    pub notes: Vec<String>,
}

/// `georef.json` of a row.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GeorefOut {
    /// The cloud's frame (UTM zone).
    pub frame: pointcloud::Frame,
    /// The along-row axis the trees were cut on (the first pass's).
    pub axis: RowAxis,
    /// Points of the row.
    pub points: u64,
    /// Trunks found (automatic split).
    pub trunks: Option<Vec<f64>>,
    /// The trees, in order along the axis.
    pub trees: Vec<TreeSpan>,
    /// Pass labels, in pass-id order.
    pub sides: Vec<String>,
    /// Each pass's georeferencing summary.
    pub passes: Vec<serde_json::Value>,
}

/// One tree's span and file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TreeSpan {
    /// File name in the georef step folder.
    pub file: String,
    /// Points.
    pub points: u64,
    /// Along-row boundaries [m].
    pub s_m: [f64; 2],
}

/// One detected fruit (`fruit.json` of a row's detect step).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Fruit {
    /// Detection id.
    pub id: u32,
    /// Centroid (E, N, h) [m].
    pub centroid: [f64; 3],
    /// Fitted sphere diameter [m].
    pub diameter_m: Option<f64>,
    /// Mass [g] (`cluster::mass`).
    pub mass_g: Option<f64>,
    /// Score.
    pub score: f64,
    /// Fruits in the detection.
    pub k: u32,
    /// Points.
    pub n_points: u32,
    /// Pass ids of its points (sorted).
    pub passes: Vec<u16>,
}

/// One tree's canopy (`canopy.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TreeCanopy {
    /// Points of the tree's file.
    pub points: u64,
    /// Top of the canopy above the ground [m].
    pub height_m: Option<f64>,
    /// Mean cross-row width of its 0.1 m slices [m].
    pub width_m: Option<f64>,
    /// Footprint area [m²] (the polygon's).
    pub area_m2: Option<f64>,
    /// Footprint (E, N) [m], closed: each slice's cross-row extent, along the row and back.
    pub polygon: Vec<[f64; 2]>,
}

fn step_err(row: &str, step: &str) -> impl Fn(&dyn std::fmt::Display) -> Error {
    let (row, step) = (row.to_string(), step.to_string());
    move |e| Error::Step {
        row: row.clone(),
        step: step.clone(),
        message: e.to_string(),
    }
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(v).expect("plain data");
    pointcloud::atomic::write_bytes(path, format!("{text}\n").as_bytes())?;
    Ok(())
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::Parameter(format!("{}: {e}", path.display())))
}

/// The georef step of a row (see the module docs).
fn georef_step(m: &Manifest, row: &Row, dir: &Path) -> Result<()> {
    let err = step_err(&row.id, "georef");
    let mut sources: Vec<CaptureSource> = row
        .passes
        .iter()
        .map(|p| CaptureSource {
            path: p.capture.clone(),
            cfg: m.decode.clone(),
            block_points: p.georef.stream_chunk_points,
            summary: None,
        })
        .collect();
    let n = sources.len();
    let mut passes = Vec::new();
    for (i, source) in sources.iter_mut().enumerate() {
        let p = &row.passes[i];
        let scan = source
            .scan()
            .map_err(|e| err(&format!("{}: {e}", p.capture.display())))?;
        let (track, report) = georef::load_track(&p.gnss, &p.georef.gnss, scan.span.start)
            .map_err(|e| err(&format!("{}: {e}", p.gnss.display())))?;
        let mut cfg = p.georef.clone();
        if n == 1 && cfg.pass_id.is_none() {
            cfg.pass_id = Some(0);
        }
        let g = Georeferencer::new(track, report, scan.span, &cfg).map_err(|e| err(&e))?;
        passes.push(georef::Pass {
            source,
            georef: g,
            input_points: scan.points,
        });
    }
    let frame = passes[0].georef.frame();
    let origin = passes[0].georef.origin();
    let axis = RowAxis::from_bearing(
        [origin[0], origin[1]],
        passes[0].georef.attitude().bearing_deg(),
    );
    let opts = StreamOptions {
        output: dir.join("row.las"),
        format: None,
        write: pointcloud::io::WriteOptions::default(),
        split: Some(match &row.trees {
            Trees::Auto => TreeSplit::Auto,
            Trees::File(f) => TreeSplit::File(f.clone()),
        }),
    };
    let report =
        georef::georeference_to_file(&mut passes, &opts, &mut |_| {}).map_err(|e| err(&e))?;
    let out = GeorefOut {
        frame,
        axis,
        points: report.output_points,
        trunks: report.trunks.clone(),
        trees: report
            .trees
            .iter()
            .map(|t| TreeSpan {
                file: t
                    .file
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                points: t.points,
                s_m: t.s_m,
            })
            .collect(),
        sides: row.passes.iter().map(|p| p.side.clone()).collect(),
        passes: report
            .summaries
            .iter()
            .map(|s| {
                let mut v = serde_json::to_value(s).unwrap_or_default();
                // Input paths relative to the manifest's folder: the step's bytes must not
                // depend on how the manifest was named (relative here, absolute on a worker).
                relative_paths(&mut v, m.path.parent().unwrap_or(Path::new("")));
                v
            })
            .collect(),
    };
    write_json(&dir.join("georef.json"), &out)
}

/// The detect step of a row.
fn detect_step(m: &Manifest, row: &Row, georef_dir: &Path, dir: &Path) -> Result<()> {
    let err = step_err(&row.id, "detect");
    let (pre, out) = cluster::stream::detect_files(
        &[georef_dir.join("row.las")],
        &m.detect,
        None,
        cluster::stream::CHUNK_POINTS,
        |_| {},
    )
    .map_err(|e| err(&e))?;
    let pass_of = |pi: u32| -> Option<u16> {
        let j = pre.index.binary_search(&pi).ok()?;
        pre.cloud.pass_id.as_ref().and_then(|p| p.get(j).copied())
    };
    let fruit: Vec<Fruit> = out
        .detections
        .iter()
        .map(|d| {
            let mut passes: Vec<u16> = d.point_indices.iter().filter_map(|&i| pass_of(i)).collect();
            passes.sort_unstable();
            passes.dedup();
            Fruit {
                id: d.id,
                centroid: d.centroid,
                diameter_m: d.sphere.as_ref().map(|s| s.diameter),
                mass_g: d.mass_g,
                score: d.score,
                k: d.k,
                n_points: d.n_points,
                passes,
            }
        })
        .collect();
    write_json(&dir.join("fruit.json"), &fruit)?;
    let mut summary = serde_json::to_value(&out.summary).unwrap_or_default();
    // Wall times (the run's and every stage's) differ from run to run; the step's files do not.
    drop_seconds(&mut summary);
    write_json(&dir.join("detect.json"), &summary)
}

/// Every `"path"` string of a JSON value (at any depth) made relative to `base` where it lies
/// under it.
fn relative_paths(v: &mut serde_json::Value, base: &Path) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, x) in o.iter_mut() {
                if k == "path"
                    && let serde_json::Value::String(p) = x
                    && let Ok(rel) = Path::new(p.as_str()).strip_prefix(base)
                {
                    *p = rel.to_string_lossy().replace('\\', "/");
                } else {
                    relative_paths(x, base);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| relative_paths(x, base)),
        _ => {}
    }
}

/// Removes every `seconds` key of a JSON value, at any depth.
fn drop_seconds(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(o) => {
            o.remove("seconds");
            o.values_mut().for_each(drop_seconds);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_seconds),
        _ => {}
    }
}

/// The canopy step of a row.
fn canopy_step(m: &Manifest, row: &Row, georef_dir: &Path, dir: &Path) -> Result<()> {
    let err = step_err(&row.id, "canopy");
    let g: GeorefOut = read_json(&georef_dir.join("georef.json"))?;
    let mut cfg = m.canopy.clone();
    cfg.row_direction = Some(g.axis.dir);
    let trees: Vec<TreeCanopy> = g
        .trees
        .iter()
        .map(|t| -> Result<TreeCanopy> {
            let empty = TreeCanopy {
                points: t.points,
                height_m: None,
                width_m: None,
                area_m2: None,
                polygon: Vec::new(),
            };
            if t.points == 0 {
                return Ok(empty);
            }
            let cloud = pointcloud::io::read(&georef_dir.join(&t.file), None)?;
            let c =
                cluster::canopy::canopy_geometry(&cloud.positions(), &cfg).map_err(|e| err(&e))?;
            let polygon = footprint(&c);
            Ok(TreeCanopy {
                points: t.points,
                height_m: Some(c.max_top_m),
                width_m: Some(c.mean_width_m),
                area_m2: (polygon.len() >= 4).then(|| ring_area(&polygon)),
                polygon,
            })
        })
        .collect::<Result<_>>()?;
    write_json(&dir.join("canopy.json"), &trees)
}

/// The canopy footprint (E, N), closed: each slice's right edge along the row, then the left
/// edges back (`u` of the slice's middle).
fn footprint(c: &cluster::canopy::CanopyGeometry) -> Vec<[f64; 2]> {
    let [dx, dy] = c.frame.direction;
    let half = c.config.slice_m / 2.0;
    let world = |u: f64, v: f64| {
        let w = v + c.frame.center;
        [dx * u - dy * w, dy * u + dx * w]
    };
    let mut ring: Vec<[f64; 2]> = c
        .slices
        .iter()
        .map(|s| world(s.u_start + half, s.v_max))
        .collect();
    ring.extend(
        c.slices
            .iter()
            .rev()
            .map(|s| world(s.u_start + half, s.v_min)),
    );
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    ring
}

/// |Area| of a closed ring (shoelace).
pub(crate) fn ring_area(r: &[[f64; 2]]) -> f64 {
    let a: f64 = r
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum();
    (a / 2.0).abs()
}

/// The inputs of a row's georef step.
fn georef_inputs(m: &Manifest, row: &Row) -> KeyInputs {
    let mut files = Vec::new();
    for (i, p) in row.passes.iter().enumerate() {
        files.push((format!("pass{i}.capture"), p.capture.clone()));
        files.push((format!("pass{i}.gnss"), p.gnss.clone()));
    }
    if let Trees::File(f) = &row.trees {
        files.push(("trees".into(), f.clone()));
    }
    KeyInputs {
        config: serde_json::json!({
            "decode": m.decode,
            "passes": row.passes.iter().map(|p| serde_json::json!({
                "georef": p.georef, "side": p.side })).collect::<Vec<_>>(),
            "trees": match &row.trees { Trees::Auto => "auto", Trees::File(_) => "file" },
        }),
        files,
        deps: vec![],
    }
}

struct RowSteps {
    georef: StepDone,
    detect: StepDone,
    canopy: StepDone,
}

fn run_row(m: &Manifest, row: &Row, store: &Store, opts: &RunOptions<'_>) -> Result<RowSteps> {
    let note = |step: &str, e: Event| {
        if let Some(p) = opts.progress {
            p(&row.id, step, e);
        }
    };
    let done = |step: &str, d: &StepDone| {
        note(step, if d.reused { Event::Reused } else { Event::Done });
    };
    note("georef", Event::Started);
    let g = store.run(
        &row.id,
        "georef",
        &georef_inputs(m, row),
        opts.force,
        |dir| georef_step(m, row, dir),
    )?;
    done("georef", &g);
    let dep = |c: serde_json::Value| KeyInputs {
        config: c,
        files: vec![],
        deps: vec![g.key.clone()],
    };
    // Plain threads, not rayon's: the steps block (their readers and writers are threads that
    // hand work to rayon's pool); on rayon's workers two blocked rows would hold every worker
    // of a 2-core pool while their LAS encoders wait for one.
    let (d, c) = std::thread::scope(|sc| {
        let canopy = sc.spawn(|| -> Result<StepDone> {
            note("canopy", Event::Started);
            let c = store.run(
                &row.id,
                "canopy",
                &dep(serde_json::to_value(&m.canopy).unwrap_or_default()),
                opts.force,
                |dir| canopy_step(m, row, &g.dir, dir),
            )?;
            done("canopy", &c);
            Ok(c)
        });
        let detect = (|| -> Result<StepDone> {
            note("detect", Event::Started);
            let d = store.run(
                &row.id,
                "detect",
                &dep(serde_json::to_value(&m.detect).unwrap_or_default()),
                opts.force,
                |dir| detect_step(m, row, &g.dir, dir),
            )?;
            done("detect", &d);
            Ok(d)
        })();
        let canopy = canopy
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (detect, canopy)
    });
    Ok(RowSteps {
        georef: g,
        detect: d?,
        canopy: c?,
    })
}

/// One independent unit of a run: a row's steps ([`ROW_STEPS`]) through the step cache. Jobs
/// share nothing but the output folder, so they may run in any order, in threads or in
/// processes on other hosts (the folder on a shared filesystem): [`plan`] → [`run_job`] for
/// each → [`finish`] is what [`run()`] does, and what `python -m fruitcloud.distributed`
/// does with one Dask task per job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Job {
    /// The row id (`[[row]] id` of the manifest).
    pub row: String,
    /// The steps the job runs, in order (georef, then detect and canopy).
    pub steps: Vec<String>,
}

/// What a job did: its row's steps, with their keys ([`finish`] reads the step folders of
/// these keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The row id.
    pub row: String,
    /// The row's steps, in [`ROW_STEPS`] order.
    pub steps: Vec<StepRecord>,
}

/// The jobs of a run of `m`: one per row, in manifest order.
pub fn plan(m: &Manifest) -> Vec<Job> {
    m.rows
        .iter()
        .map(|r| Job {
            row: r.id.clone(),
            steps: ROW_STEPS.iter().map(|s| s.to_string()).collect(),
        })
        .collect()
}

fn job_row<'m>(m: &'m Manifest, row: &str) -> Result<&'m Row> {
    m.rows.iter().find(|r| r.id == row).ok_or_else(|| {
        Error::Parameter(format!(
            "{}: no row {row:?} in the manifest (its rows: {})",
            m.path.display(),
            m.rows
                .iter()
                .map(|r| r.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}

/// Runs one job of [`plan`] into `out_dir` (created): its row's steps, each reused when a
/// complete folder of its key is there (unless `opts.force`).
pub fn run_job(
    m: &Manifest,
    out_dir: &Path,
    job: &Job,
    opts: &RunOptions<'_>,
) -> Result<JobRecord> {
    let want: Vec<String> = ROW_STEPS.iter().map(|s| s.to_string()).collect();
    if job.steps != want {
        return Err(Error::Parameter(format!(
            "job of row {:?}: steps {:?}, but a row job runs {want:?}",
            job.row, job.steps
        )));
    }
    let row = job_row(m, &job.row)?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let s = run_row(m, row, &Store::new(out_dir), opts)?;
    let record = |name: &str, d: &StepDone| StepRecord {
        row: row.id.clone(),
        step: name.into(),
        key: d.key.clone(),
        reused: d.reused,
        seconds: d.seconds,
    };
    Ok(JobRecord {
        row: row.id.clone(),
        steps: vec![
            record("georef", &s.georef),
            record("detect", &s.detect),
            record("canopy", &s.canopy),
        ],
    })
}

/// The row's steps of `records` as found in the output folder: every row of `m` needs one
/// record, and each of its steps a complete folder of the record's key.
fn row_steps(m: &Manifest, store: &Store, records: &[JobRecord]) -> Result<Vec<RowSteps>> {
    m.rows
        .iter()
        .map(|r| -> Result<RowSteps> {
            let mut found = records.iter().filter(|j| j.row == r.id);
            let (Some(j), None) = (found.next(), found.next()) else {
                return Err(Error::Parameter(format!(
                    "row {:?} of {}: needs exactly one job record, got {} (run every job of the \
                     plan, once, before finishing)",
                    r.id,
                    m.path.display(),
                    records.iter().filter(|j| j.row == r.id).count()
                )));
            };
            let step = |name: &str| -> Result<StepDone> {
                let s = j.steps.iter().find(|s| s.step == name).ok_or_else(|| {
                    Error::Parameter(format!(
                        "the job record of row {:?} has no {name} step",
                        r.id
                    ))
                })?;
                let dir = store.dir(&r.id, name);
                if !Store::complete(&dir, &s.key) {
                    return Err(Error::Step {
                        row: r.id.clone(),
                        step: name.into(),
                        message: format!(
                            "{} holds no complete step of key {} (did the job write to another \
                             folder? every worker must see the output folder at the same path)",
                            dir.display(),
                            s.key
                        ),
                    });
                }
                Ok(StepDone {
                    dir,
                    key: s.key.clone(),
                    reused: s.reused,
                    seconds: s.seconds,
                })
            };
            Ok(RowSteps {
                georef: step("georef")?,
                detect: step("detect")?,
                canopy: step("canopy")?,
            })
        })
        .collect()
}

/// Runs the orchard of `m` into `out_dir` (see the module docs): [`plan`], every job
/// ([`run_job`], rows in parallel), [`finish`].
pub fn run(m: &Manifest, out_dir: &Path, opts: &RunOptions<'_>) -> Result<OrchardSummary> {
    let t0 = Instant::now();
    // One plain thread per row (see `run_row`: blocking steps must not sit on rayon's workers);
    // the work inside each step is rayon's.
    let jobs = plan(m);
    let records: Vec<JobRecord> = std::thread::scope(|sc| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|j| sc.spawn(move || run_job(m, out_dir, j, opts)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect::<Result<_>>()
    })?;
    finish(m, out_dir, &records, opts, t0)
}

/// The orchard step over the rows' steps of `records` (one [`JobRecord`] per row, any order),
/// then the orchard's files in `out_dir` and `run.json` (whose `seconds` count from `started`).
pub fn finish(
    m: &Manifest,
    out_dir: &Path,
    records: &[JobRecord],
    opts: &RunOptions<'_>,
    started: Instant,
) -> Result<OrchardSummary> {
    let t0 = started;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let store = Store::new(out_dir);
    let rows = row_steps(m, &store, records)?;

    // The orchard step.
    let mut files = Vec::new();
    for r in &m.rows {
        if let Some(f) = &r.field_counts {
            files.push((format!("{}.field_counts", r.id), f.clone()));
        }
        if let Some(g) = &r.gt {
            files.push((format!("{}.gt", r.id), g.clone()));
        }
    }
    let inputs = KeyInputs {
        config: serde_json::json!({
            "name": m.name,
            "yield": m.yield_model,
            "rows": m.rows.iter().map(|r| &r.id).collect::<Vec<_>>(),
        }),
        files,
        deps: rows
            .iter()
            .flat_map(|r| [&r.georef.key, &r.detect.key, &r.canopy.key])
            .cloned()
            .collect(),
    };
    if let Some(p) = opts.progress {
        p(ORCHARD_GROUP, ORCHARD_STEP, Event::Started);
    }
    let mut notes = Vec::new();
    let o = store.run(ORCHARD_GROUP, ORCHARD_STEP, &inputs, opts.force, |dir| {
        let data = orchard_data(m, &rows)?;
        outputs::write_all(dir, &data)
    })?;
    if let Some(p) = opts.progress {
        p(
            ORCHARD_GROUP,
            ORCHARD_STEP,
            if o.reused { Event::Reused } else { Event::Done },
        );
    }
    // The orchard's files, copied out of the step folder (only when they differ).
    let mut out_files = Vec::new();
    for name in outputs::FILES {
        let src = o.dir.join(name);
        if !src.exists() {
            continue;
        }
        let dst = out_dir.join(name);
        let bytes = std::fs::read(&src).map_err(|e| Error::io(&src, e))?;
        if std::fs::read(&dst).ok().as_deref() != Some(&bytes[..]) {
            pointcloud::atomic::write_bytes(&dst, &bytes)?;
        }
        out_files.push(name.to_string());
    }
    let summary_json: outputs::OrchardJson = read_json(&o.dir.join("orchard.json"))?;

    let mut steps = Vec::new();
    for (r, s) in m.rows.iter().zip(&rows) {
        for (name, d) in [
            ("georef", &s.georef),
            ("detect", &s.detect),
            ("canopy", &s.canopy),
        ] {
            steps.push(StepRecord {
                row: r.id.clone(),
                step: name.into(),
                key: d.key.clone(),
                reused: d.reused,
                seconds: d.seconds,
            });
        }
    }
    steps.push(StepRecord {
        row: ORCHARD_GROUP.into(),
        step: ORCHARD_STEP.into(),
        key: o.key.clone(),
        reused: o.reused,
        seconds: o.seconds,
    });
    let steps_run = steps.iter().filter(|s| !s.reused).count();
    let steps_reused = steps.len() - steps_run;
    if steps_run == 0 {
        notes.push("nothing changed: every step reused, no work done".into());
    }
    notes.extend(summary_json.notes.iter().cloned());
    let summary = OrchardSummary {
        manifest: m.path.clone(),
        out_dir: out_dir.to_path_buf(),
        name: m.name.clone(),
        rows: m.rows.len(),
        trees: summary_json.trees,
        detections: summary_json.detections,
        mass_kg_detected: summary_json.mass_kg_detected,
        mass_kg_count_corrected: summary_json.mass_kg_count_corrected,
        yield_rmse: summary_json.yield_rmse,
        yield_no_model: summary_json.yield_no_model.clone(),
        steps_run,
        steps_reused,
        steps,
        seconds: t0.elapsed().as_secs_f64(),
        files: out_files,
        notes,
    };
    write_json(&out_dir.join("run.json"), &summary)?;
    Ok(summary)
}

/// Everything the orchard's files show, from the rows' step folders.
fn orchard_data(m: &Manifest, rows: &[RowSteps]) -> Result<OrchardData> {
    let mut notes = Vec::new();
    let mut zone: Option<UtmZone> = None;
    let mut row_records = Vec::new();
    let mut trees: Vec<TreeRecord> = Vec::new();
    let mut fruit_out: Vec<FruitRecord> = Vec::new();
    for (r, s) in m.rows.iter().zip(rows) {
        let g: GeorefOut = read_json(&s.georef.dir.join("georef.json"))?;
        let fruit: Vec<Fruit> = read_json(&s.detect.dir.join("fruit.json"))?;
        let canopy: Vec<TreeCanopy> = read_json(&s.canopy.dir.join("canopy.json"))?;
        let z = match g.frame {
            pointcloud::Frame::Utm { zone, north } => UtmZone { zone, north },
            ref f => {
                return Err(Error::Step {
                    row: r.id.clone(),
                    step: ORCHARD_STEP.into(),
                    message: format!("the georeferenced row is not in UTM: {f:?}"),
                });
            }
        };
        match zone {
            None => zone = Some(z),
            Some(z0) if z0 != z => {
                return Err(Error::Step {
                    row: r.id.clone(),
                    step: ORCHARD_STEP.into(),
                    message: format!(
                        "the row is in UTM zone {}{} but the first row in {}{}: one orchard, one zone",
                        z.zone,
                        if z.north { "N" } else { "S" },
                        z0.zone,
                        if z0.north { "N" } else { "S" }
                    ),
                });
            }
            Some(_) => {}
        }
        let bounds: Vec<f64> = match g.trees.first() {
            Some(t0) => std::iter::once(t0.s_m[0])
                .chain(g.trees.iter().map(|t| t.s_m[1]))
                .collect(),
            None => Vec::new(),
        };
        if g.trees.is_empty() {
            notes.push(format!(
                "row {}: no tree found (no trunk, or no boundaries)",
                r.id
            ));
        }
        let field = match &r.field_counts {
            Some(p) => {
                let f = pointcloud::FieldCounts::read(p)?;
                if f.trees.len() == g.trees.len() {
                    Some(f)
                } else {
                    notes.push(format!(
                        "row {}: {} has {} trees but the row was cut into {}; its counts are not used",
                        r.id,
                        p.display(),
                        f.trees.len(),
                        g.trees.len()
                    ));
                    None
                }
            }
            None => None,
        };
        let gt = match &r.gt {
            Some(p) => Some(pointcloud::gt::read_annotations(p)?),
            None => None,
        };
        let tree_of = |e: f64, n: f64| -> Option<usize> {
            let s = g.axis.s(e, n);
            let k = bounds.partition_point(|&b| b <= s);
            k.checked_sub(1).filter(|_| k < bounds.len())
        };
        let first_tree = trees.len();
        for (i, t) in g.trees.iter().enumerate() {
            let c = canopy.get(i);
            let name = field
                .as_ref()
                .map(|f| f.trees[i].0.clone())
                .unwrap_or_else(|| format!("Tree{:02}", i + 1));
            trees.push(TreeRecord {
                row: r.id.clone(),
                tree: i as u32 + 1,
                name,
                s_m: t.s_m,
                points: t.points,
                detections: 0,
                sized: 0,
                diameter_sum_m: 0.0,
                masses_g: Vec::new(),
                field_count: field.as_ref().map(|f| f.trees[i].1),
                gt_fruits: gt.as_ref().map(|_| 0),
                predicted: None,
                mass: None,
                canopy_height_m: c.and_then(|c| c.height_m),
                canopy_width_m: c.and_then(|c| c.width_m),
                canopy_area_m2: c.and_then(|c| c.area_m2),
                polygon: match c {
                    Some(c) if c.polygon.len() >= 4 => c.polygon.clone(),
                    _ => segment(&g.axis, t.s_m, 0.5),
                },
            });
        }
        if let Some(gt) = &gt {
            for f in gt {
                if let Some(k) = tree_of(f.center[0], f.center[1])
                    && let Some(n) = trees[first_tree + k].gt_fruits.as_mut()
                {
                    *n += 1;
                }
            }
        }
        let mut det = 0u64;
        for f in &fruit {
            let k = tree_of(f.centroid[0], f.centroid[1]);
            if let Some(k) = k {
                let t = &mut trees[first_tree + k];
                t.detections += u64::from(f.k);
                t.masses_g.push(f.mass_g);
                if let (Some(d), Some(_)) = (f.diameter_m, f.mass_g) {
                    t.sized += 1;
                    t.diameter_sum_m += d;
                }
            }
            det += u64::from(f.k);
            fruit_out.push(FruitRecord {
                row: r.id.clone(),
                tree: k.map(|k| k as u32 + 1),
                id: f.id,
                position: f.centroid,
                passes: f
                    .passes
                    .iter()
                    .map(|&p| {
                        g.sides
                            .get(usize::from(p))
                            .cloned()
                            .unwrap_or_else(|| p.to_string())
                    })
                    .collect::<Vec<_>>()
                    .join(","),
                diameter_mm: f.diameter_m.map(|d| d * 1000.0),
                mass_g: f.mass_g,
                score: f.score,
                k: f.k,
            });
        }
        // The row line: along the axis through the trees' canopy, from the first boundary to
        // the last.
        let line = match (bounds.first(), bounds.last()) {
            (Some(&a), Some(&b)) => {
                let off = row_offset(&g.axis, &trees[first_tree..]);
                vec![at(&g.axis, a, off), at(&g.axis, b, off)]
            }
            _ => Vec::new(),
        };
        row_records.push(RowRecord {
            id: r.id.clone(),
            trees: g.trees.len(),
            points: g.points,
            detections: det,
            passes: r.passes.len(),
            line,
        });
    }
    // One yield model over every tree with a field count.
    let counted: Vec<usize> = (0..trees.len())
        .filter(|&i| trees[i].field_count.is_some())
        .collect();
    let mut yield_rmse = None;
    let mut yield_no_model = None;
    if counted.is_empty() {
        yield_no_model = Some("no field counts in the manifest".to_string());
    } else if let Some(why) = cluster::yield_model::no_model_reason(counted.len(), &m.yield_model) {
        yield_no_model = Some(why);
    } else {
        let counts: Vec<cluster::yield_model::TreeCount> = counted
            .iter()
            .map(|&i| cluster::yield_model::TreeCount {
                tree: format!("{}/{}", trees[i].row, trees[i].name),
                detections: trees[i].detections as f64,
                field: f64::from(trees[i].field_count.unwrap_or(0)),
            })
            .collect();
        match cluster::yield_model::leave_one_out(&counts, &m.yield_model) {
            Ok(y) => {
                for (&i, f) in counted.iter().zip(&y.folds) {
                    trees[i].predicted = Some(f.predicted);
                }
                yield_rmse = Some(y.rmse);
            }
            Err(e) => yield_no_model = Some(e.to_string()),
        }
    }
    if let Some(why) = &yield_no_model {
        notes.push(format!("no yield model: {why}"));
    }
    for t in &mut trees {
        t.mass = Some(cluster::mass::tree_mass(
            t.masses_g.iter().copied(),
            t.predicted,
        ));
    }
    Ok(OrchardData {
        name: m.name.clone(),
        zone: zone.unwrap_or(UtmZone {
            zone: 31,
            north: true,
        }),
        rows: row_records,
        trees,
        fruit: fruit_out,
        yield_rmse,
        yield_no_model,
        notes,
    })
}

/// (E, N) of along-row position `s` at cross-row offset `v` (left of the axis positive).
fn at(axis: &RowAxis, s: f64, v: f64) -> [f64; 2] {
    let [dx, dy] = axis.dir;
    [
        axis.origin[0] + s * dx - v * dy,
        axis.origin[1] + s * dy + v * dx,
    ]
}

/// The cross-row offset of the trees' canopy from the axis (mean over the footprints'
/// vertices), 0 without one.
fn row_offset(axis: &RowAxis, trees: &[TreeRecord]) -> f64 {
    let [dx, dy] = axis.dir;
    let (mut sum, mut n) = (0.0, 0usize);
    for t in trees.iter().filter(|t| t.canopy_area_m2.is_some()) {
        for p in &t.polygon {
            sum += -(p[0] - axis.origin[0]) * dy + (p[1] - axis.origin[1]) * dx;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The row segment `[s0, s1]` as a rectangle `half` metres either side of the axis, closed.
fn segment(axis: &RowAxis, s: [f64; 2], half: f64) -> Vec<[f64; 2]> {
    let first = at(axis, s[0], -half);
    vec![
        first,
        at(axis, s[1], -half),
        at(axis, s[1], half),
        at(axis, s[0], half),
        first,
    ]
}

/// Paths of the step folders of a row (for tests and tools).
pub fn step_dir(out_dir: &Path, row: &str, step: &str) -> PathBuf {
    Store::new(out_dir).dir(row, step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_relative_to_the_manifest() {
        let mut v =
            serde_json::json!({"track": {"path": "/a/O/r1/g.txt"}, "x": [{"path": "/b/g.txt"}]});
        relative_paths(&mut v, Path::new("/a/O"));
        assert_eq!(
            v,
            serde_json::json!({"track": {"path": "r1/g.txt"}, "x": [{"path": "/b/g.txt"}]})
        );
        let mut w = serde_json::json!({"path": "O/r1/g.txt"});
        relative_paths(&mut w, Path::new("O"));
        assert_eq!(w, serde_json::json!({"path": "r1/g.txt"}));
    }

    #[test]
    fn drop_seconds_at_every_depth() {
        let mut v =
            serde_json::json!({"seconds": 1, "a": [{"seconds": 2, "n": 3}], "b": {"seconds": 4}});
        drop_seconds(&mut v);
        assert_eq!(v, serde_json::json!({"a": [{"n": 3}], "b": {}}));
    }

    #[test]
    fn ring_area_of_a_unit_square() {
        let r = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]];
        assert!((ring_area(&r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn segment_lies_along_the_axis() {
        let axis = RowAxis::from_bearing([100.0, 200.0], 0.0); // north
        let r = segment(&axis, [1.0, 3.0], 0.5);
        assert_eq!(r.len(), 5);
        assert!((ring_area(&r) - 2.0).abs() < 1e-9);
        // North-bound: s along +N, left (+v) is west.
        let p = at(&axis, 2.0, 1.0);
        assert!((p[0] - 99.0).abs() < 1e-9 && (p[1] - 202.0).abs() < 1e-9);
    }
}
