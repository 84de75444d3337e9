//! A simulated orchard: `R` parallel rows, each simulated as `fruitcloud simulate` simulates one
//! (`sim::output::simulate_with`: every pass's pcap, GNSS track, annotations, field counts), in
//! `OUT/row_<i>/`, plus `OUT/orchard.toml`, a manifest ready to run.
//!
//! - Row `i` (1-based) is the configured row moved `(i − 1) · spacing` metres east
//!   (`scene.utm_origin`), so all rows sit in one UTM zone at their true offsets. The default
//!   spacing is [`default_row_spacing`]: twice the scanner's distance from the row centre line
//!   (`mtls.distance_from_row_m`, 2.4 m → 4.8 m), so that the alleys of neighbouring rows are
//!   driven along the same line, halfway between the rows.
//! - Row `i`'s seed is [`row_seed`]`(seed, i)` (a SplitMix64 step of the master seed and the row
//!   number): rows differ, and the same master seed gives the same orchard.
//! - The manifest cuts the trees with a boundaries file `row_<i>/trees.txt` (`E N` per line:
//!   halfway between neighbouring trunks and, beyond the end trunks, the canopy's half length
//!   (at least half the largest tree spacing), from the scene's trunk positions — a planting
//!   plan), names the annotations and field counts, and
//!   sets each pass's lever arm from its sensor height.

use crate::error::{Error, Result};
use sim::SimConfig;
use sim::mtls::PassSpec;
use sim::output::{RunOptions, Sensors, Summary};
use std::fmt::Write as _;
use std::path::Path;

/// The default row spacing of [`simulate_rows`]: `2 · mtls.distance_from_row_m` [m].
pub fn default_row_spacing(cfg: &SimConfig) -> f64 {
    2.0 * cfg.mtls.distance_from_row_m
}

/// The seed of row `i` (1-based) of an orchard simulated with master seed `seed`.
pub fn row_seed(seed: u64, i: usize) -> u64 {
    let mut z = seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What [`simulate_rows`] did.
#[derive(Debug, serde::Serialize)]
pub struct OrchardSimSummary {
    /// The manifest written.
    pub manifest: std::path::PathBuf,
    /// Row spacing [m].
    pub row_spacing_m: f64,
    /// Each row's simulation.
    pub rows: Vec<Summary>,
}

/// The trunk bases (E, N) of a simulated row, from its `scene.json`.
fn trunks(scene_json: &Path) -> Result<Vec<[f64; 2]>> {
    let text = std::fs::read_to_string(scene_json).map_err(|e| Error::io(scene_json, e))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::Parameter(format!("{}: {e}", scene_json.display())))?;
    let trees = v["trees"].as_array().cloned().unwrap_or_default();
    trees
        .iter()
        .map(|t| {
            let b = &t["base_utm"];
            match (b[0].as_f64(), b[1].as_f64()) {
                (Some(e), Some(n)) => Ok([e, n]),
                _ => Err(Error::Parameter(format!(
                    "{}: a tree without base_utm [E, N, h]",
                    scene_json.display()
                ))),
            }
        })
        .collect()
}

/// Boundaries around trunk positions (E, N) along the unit direction `dir`: midpoints between
/// neighbours, and `end` metres beyond the end trunks (the end trees have no neighbour to share
/// their canopy with).
fn boundaries(trunks: &[[f64; 2]], end: f64, dir: [f64; 2]) -> Vec<[f64; 2]> {
    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let step = |p: [f64; 2], d: f64| [p[0] + d * dir[0], p[1] + d * dir[1]];
    let (Some(&first), Some(&last)) = (trunks.first(), trunks.last()) else {
        return vec![];
    };
    let mut b = vec![step(first, -end)];
    b.extend(trunks.windows(2).map(|w| mid(w[0], w[1])));
    b.push(step(last, end));
    b
}

/// Simulates `rows` rows of `cfg` into `out_dir` (see the module docs). `progress(row, stage,
/// done, total)` as `sim::output::simulate_with` reports it.
pub fn simulate_rows(
    cfg: &SimConfig,
    passes: &[PassSpec],
    rows: usize,
    spacing_m: Option<f64>,
    out_dir: &Path,
    progress: &dyn Fn(usize, &str, u64, u64),
) -> Result<OrchardSimSummary> {
    if rows == 0 {
        return Err(Error::Parameter("--rows must be at least 1".into()));
    }
    let spacing = spacing_m.unwrap_or_else(|| default_row_spacing(cfg));
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(Error::Parameter(format!(
            "--row-spacing {spacing}: expected a positive distance in metres"
        )));
    }
    if passes.is_empty() {
        return Err(Error::Parameter(
            "an orchard needs at least one LiDAR pass".into(),
        ));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let opts = RunOptions {
        passes: passes.to_vec(),
        ..RunOptions::default()
    };
    let mut toml = String::new();
    let _ = writeln!(
        toml,
        "# Written by fruitcloud simulate --rows {rows} (seed {}, row spacing {spacing} m).\n\
         # Run: fruitcloud orchard orchard.toml -o RESULTS\n\n[orchard]\nname = \"simulated \
         orchard (seed {})\"\n\n[georef.gnss]\n# GRAP TXT tracks carry no zone: the scene's.\n\
         utm_zone = \"{}N\"\n",
        cfg.seed, cfg.seed, cfg.scene.utm_zone
    );
    let mut sums = Vec::new();
    for i in 1..=rows {
        let mut c = cfg.clone();
        c.seed = row_seed(cfg.seed, i);
        c.scene.utm_origin[0] += (i - 1) as f64 * spacing;
        let id = format!("row_{i}");
        let dir = out_dir.join(&id);
        let s = sim::output::simulate_with(&c, &opts, Sensors::default(), &dir, &|st, d, n| {
            progress(i, st, d, n)
        })
        .map_err(|e| Error::Parameter(format!("simulating {id}: {e}")))?;
        // The trees run along local +y (north).
        let t = trunks(&dir.join("scene.json"))?;
        // Beyond the end trunks: the canopy's reach, at least half a tree spacing.
        let end = c
            .scene
            .canopy
            .half_length_m
            .max(c.scene.tree_spacing_m[1] / 2.0);
        let mut b = String::from("# Tree boundaries (E N, UTM m) from the planting plan.\n");
        for p in boundaries(&t, end, [0.0, 1.0]) {
            let _ = writeln!(b, "{:.3} {:.3}", p[0], p[1]);
        }
        pointcloud::atomic::write_bytes(dir.join("trees.txt"), b.as_bytes())?;
        let _ = writeln!(
            toml,
            "[[row]]\nid = \"{id}\"\ntrees = \"{id}/trees.txt\"\ngt = \"{id}/gt/annotations\"\n\
             field_counts = \"{id}/gt/field_counts.csv\"\n"
        );
        for p in passes {
            let name = p.name();
            let lever = name.split('-').next().unwrap_or("h1");
            let side = name.split('-').nth(1).unwrap_or("").to_ascii_uppercase();
            let side = if p.air { format!("{side}-af") } else { side };
            let _ = writeln!(
                toml,
                "[[row.pass]]\ncapture = \"{id}/lidar/{name}.pcap\"\ngnss = \"{id}/gnss/{name}.txt\"\n\
                 lever_arm = \"{lever}\"\nside = \"{side}\"\n"
            );
        }
        sums.push(s);
    }
    let manifest = out_dir.join("orchard.toml");
    pointcloud::atomic::write_bytes(&manifest, toml.as_bytes())?;
    Ok(OrchardSimSummary {
        manifest,
        row_spacing_m: spacing,
        rows: sums,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_seeds_differ_and_repeat() {
        assert_ne!(row_seed(9, 1), row_seed(9, 2));
        assert_ne!(row_seed(9, 1), row_seed(10, 1));
        assert_eq!(row_seed(9, 2), row_seed(9, 2));
    }

    #[test]
    fn boundaries_are_midpoints_and_half_gaps() {
        let b = boundaries(&[[0.0, 0.0], [0.0, 1.0], [0.0, 3.0]], 0.5, [0.0, 1.0]);
        let n: Vec<f64> = b.iter().map(|p| p[1]).collect();
        assert_eq!(n, vec![-0.5, 0.5, 2.0, 3.5]);
        let b = boundaries(&[[5.0, 2.0]], 0.5, [0.0, 1.0]);
        assert_eq!(b, vec![[5.0, 1.5], [5.0, 2.5]]);
        assert!(boundaries(&[], 0.5, [0.0, 1.0]).is_empty());
    }
}
