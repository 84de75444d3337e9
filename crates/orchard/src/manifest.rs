//! The orchard manifest (`orchard.toml`): the rows, each row's passes, how its trees are cut and
//! its optional ground truth, and the stages' configuration for the whole orchard.
//!
//! ```toml
//! [orchard]
//! name = "LFuji block 3"
//! detect_preset = "transfer"        # transfer (default) or p4; [detect] is laid over it
//!
//! [georef.gnss]                     # over georef::GeorefConfig, for every pass
//! utm_zone = "31N"                  # GRAP TXT tracks carry no zone
//!
//! [detect]                          # over the preset: any key of `fruitcloud params --section detect`
//! mass.cultivar = "fuji"
//!
//! [[row]]
//! id = "row_1"
//! trees = "auto"                    # or a boundaries file (`s`, or `E N`, per line)
//! gt = "row_1/gt/annotations"       # optional: annotated fruit (counts per tree in trees.csv)
//! field_counts = "row_1/gt/field_counts.csv"   # optional: the yield model's training counts
//!
//! [[row.pass]]
//! capture = "row_1/lidar/h1-e.pcap" # pcap, pcapng or MCAP
//! gnss = "row_1/gnss/h1-e.txt"      # GRAP TXT, NMEA, CSV or NavSatFix MCAP
//! lever_arm = "h1"                  # h1, h2, grap-mtls or [x, y, z] m (default: [georef])
//! side = "E"                        # a label for the fruit layer's pass ids
//! ```
//!
//! Paths are relative to the manifest's folder. Sections and keys not listed are errors; each
//! error names the manifest, the key and (for TOML syntax and unknown keys of the manifest's
//! own tables) the line. The stage sections `[decode]`, `[georef]`, `[detect]`, `[canopy]` and
//! `[yield]` are laid key by key over the libraries' defaults (the detection preset for
//! `[detect]`), as `--config` files are ([`pointcloud::config::overlay_on`]); a pass's
//! `[row.pass.georef]` is laid over the resolved `[georef]`. `fruitcloud params --section
//! orchard` prints the resolved defaults ([`ManifestDefaults`]), each manifest table under
//! `orchard.` (`[orchard.detect]` there is the manifest's `[detect]`, `[orchard.orchard]` its
//! `[orchard]`, `[orchard.row]` the defaults of a `[[row]]`).

use crate::error::{Error, Result};
use cluster::canopy::CanopyConfig;
use cluster::pipeline::{DetectConfig, Preset};
use cluster::yield_model::YieldConfig;
use georef::GeorefConfig;
use pcap_velodyne::DecodeConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The manifest as written (paths unresolved, stage sections as tables).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// `[orchard]`.
    pub orchard: OrchardSection,
    /// `[decode]` over `pcap_velodyne::DecodeConfig::default()`.
    #[serde(default)]
    pub decode: toml::Table,
    /// `[georef]` over `georef::GeorefConfig::default()`.
    #[serde(default)]
    pub georef: toml::Table,
    /// `[detect]` over the detection preset.
    #[serde(default)]
    pub detect: toml::Table,
    /// `[canopy]` over `cluster::canopy::CanopyConfig::default()` (the row direction is the
    /// row's own).
    #[serde(default)]
    pub canopy: toml::Table,
    /// `[yield]` over `cluster::yield_model::YieldConfig::default()`.
    #[serde(default, rename = "yield")]
    pub yield_model: toml::Table,
    /// `[[row]]`, in order.
    #[serde(rename = "row")]
    pub rows: Vec<RowEntry>,
}

/// `[orchard]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrchardSection {
    /// The orchard's name (report title).
    pub name: String,
    /// Detection preset `[detect]` is laid over: `transfer` (default) or `p4` (`p5` needs a
    /// models file, which a manifest does not name yet).
    #[serde(default = "default_preset")]
    pub detect_preset: String,
}

fn default_preset() -> String {
    "transfer".into()
}

/// One `[[row]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowEntry {
    /// Row id: letters, digits, `_`, `-`, `.`; unique (it names the row's step folders).
    pub id: String,
    /// `auto` (trunks found in the low part of the row, `georef::split`) or a boundaries file.
    #[serde(default = "default_trees")]
    pub trees: String,
    /// Annotated fruit (a folder of annotation TXT files), optional.
    #[serde(default)]
    pub gt: Option<PathBuf>,
    /// Field counts (`tree,count` CSV, trees in along-row order), optional.
    #[serde(default)]
    pub field_counts: Option<PathBuf>,
    /// `[[row.pass]]`: the passes, merged in order.
    #[serde(rename = "pass")]
    pub passes: Vec<PassEntry>,
}

fn default_trees() -> String {
    "auto".into()
}

/// A lever arm: a name (`h1`, `h2`, `grap-mtls`) or `[x, y, z]` metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LeverArm {
    /// `h1`, `h2`, `grap-mtls`.
    Name(String),
    /// The antenna in the sensor frame [m].
    Xyz([f64; 3]),
}

/// One `[[row.pass]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassEntry {
    /// The capture: pcap, pcapng or MCAP.
    pub capture: PathBuf,
    /// The GNSS track.
    pub gnss: PathBuf,
    /// A georef preset applied over `[georef]` (`grap-mtls`, `h1`, `h2`), before `lever_arm`.
    #[serde(default)]
    pub preset: Option<String>,
    /// Lever arm (overrides `[georef] lever_arm_m`).
    #[serde(default)]
    pub lever_arm: Option<LeverArm>,
    /// Label of the pass (e.g. `E`, `W`), written in the fruit layer's pass ids.
    #[serde(default)]
    pub side: Option<String>,
    /// Keys of `[georef]` for this pass only.
    #[serde(default)]
    pub georef: toml::Table,
}

/// How a row is cut into trees.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Trees {
    /// Trunks found automatically.
    Auto,
    /// A boundaries file.
    File(PathBuf),
}

/// A pass, resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pass {
    /// The capture.
    pub capture: PathBuf,
    /// The GNSS track.
    pub gnss: PathBuf,
    /// The label (default `1`, `2`, … in pass order).
    pub side: String,
    /// Its georeferencing.
    pub georef: GeorefConfig,
}

/// A row, resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Id.
    pub id: String,
    /// Tree cut.
    pub trees: Trees,
    /// Annotations.
    pub gt: Option<PathBuf>,
    /// Field counts.
    pub field_counts: Option<PathBuf>,
    /// Passes.
    pub passes: Vec<Pass>,
}

/// The manifest, resolved: paths absolute (from the manifest's folder), configurations complete.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Manifest {
    /// The manifest file.
    pub path: PathBuf,
    /// The orchard's name.
    pub name: String,
    /// Decoding.
    pub decode: DecodeConfig,
    /// Detection (the preset with `[detect]` over it).
    pub detect: DetectConfig,
    /// Canopy geometry.
    pub canopy: CanopyConfig,
    /// Yield model.
    pub yield_model: YieldConfig,
    /// The rows.
    pub rows: Vec<Row>,
}

/// The defaults a manifest starts from (`fruitcloud params --section orchard`).
#[derive(Debug, Clone, Serialize)]
pub struct ManifestDefaults {
    /// `[orchard]` keys with defaults.
    pub orchard: OrchardDefaults,
    /// `[decode]`.
    pub decode: DecodeConfig,
    /// `[georef]`.
    pub georef: GeorefConfig,
    /// `[detect]` (the transfer preset).
    pub detect: DetectConfig,
    /// `[canopy]`.
    pub canopy: CanopyConfig,
    /// `[yield]`.
    #[serde(rename = "yield")]
    pub yield_model: YieldConfig,
    /// `[[row]]` keys with defaults.
    pub row: RowDefaults,
}

/// `[orchard]` defaults.
#[derive(Debug, Clone, Serialize)]
pub struct OrchardDefaults {
    /// See [`OrchardSection::detect_preset`].
    pub detect_preset: String,
}

/// `[[row]]` defaults.
#[derive(Debug, Clone, Serialize)]
pub struct RowDefaults {
    /// See [`RowEntry::trees`].
    pub trees: String,
}

impl Default for ManifestDefaults {
    fn default() -> Self {
        ManifestDefaults {
            orchard: OrchardDefaults {
                detect_preset: default_preset(),
            },
            decode: DecodeConfig::default(),
            georef: GeorefConfig::default(),
            detect: Preset::Transfer.config(),
            canopy: CanopyConfig::default(),
            yield_model: YieldConfig::default(),
            row: RowDefaults {
                trees: default_trees(),
            },
        }
    }
}

/// The 1-based line of the first `key =` (or `[...key...]`) at or after the line holding
/// `after` (a section header), if any.
fn line_of(text: &str, key: &str, after: Option<&str>) -> Option<usize> {
    let start = after
        .and_then(|h| text.lines().position(|l| l.trim_start().starts_with(h)))
        .unwrap_or(0);
    text.lines().enumerate().skip(start).find_map(|(i, l)| {
        let t = l.trim_start();
        let bare = t.strip_prefix(key).is_some_and(|r| {
            let r = r.trim_start();
            r.starts_with('=') || r.starts_with('.')
        });
        let dotted = t.contains(&format!(".{key}")) && t.contains('=');
        (bare || dotted).then_some(i + 1)
    })
}

/// `section` of the manifest laid over `base`; an unknown key or a wrong type names the
/// section, the key and its line.
fn overlay<T: serde::de::DeserializeOwned + Serialize>(
    path: &Path,
    text: &str,
    section: &str,
    base: &T,
    table: &toml::Table,
) -> Result<T> {
    let over = serde_json::to_value(table).map_err(|e| Error::Manifest {
        path: path.to_path_buf(),
        message: format!("[{section}]: {e}"),
    })?;
    pointcloud::config::overlay_on(base, over).map_err(|e| {
        let msg = e.to_string();
        // serde names the offending key between backticks.
        let key = msg.split('`').nth(1).unwrap_or("").to_string();
        let header = format!("[{}", section.split('.').next().unwrap_or(section));
        let line = (!key.is_empty())
            .then(|| line_of(text, &key, Some(&header)))
            .flatten();
        Error::Manifest {
            path: path.to_path_buf(),
            message: match line {
                Some(l) => format!("[{section}] key `{key}` (line {l}): {msg}"),
                None => format!("[{section}]: {msg}"),
            },
        }
    })
}

/// The 1-based line holding the text `value` (a path as written), if any.
fn line_of_value(text: &str, value: &str) -> Option<usize> {
    text.lines()
        .position(|l| l.contains(&format!("\"{value}\"")) || l.contains(&format!("'{value}'")))
        .map(|i| i + 1)
}

/// Reads and resolves a manifest (see the module docs). Every named file must exist.
pub fn load(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse(path, &text)
}

/// [`load`] on the manifest's text (`path` names it in errors and anchors relative paths).
pub fn parse(path: &Path, text: &str) -> Result<Manifest> {
    let merr = |message: String| Error::Manifest {
        path: path.to_path_buf(),
        message,
    };
    let file: ManifestFile = toml::from_str(text).map_err(|e| {
        // toml's message carries the line, column and key; keep it on one line per part.
        merr(e.to_string().trim_end().replace("\n\n", "\n"))
    })?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let preset: Preset = file
        .orchard
        .detect_preset
        .parse()
        .map_err(|e| merr(format!("[orchard] detect_preset: {e}")))?;
    if preset == Preset::P5 {
        return Err(merr(
            "[orchard] detect_preset = \"p5\": the SVM preset needs a models file, which a \
             manifest cannot name yet; expected transfer or p4"
                .into(),
        ));
    }
    let decode: DecodeConfig =
        overlay(path, text, "decode", &DecodeConfig::default(), &file.decode)?;
    let georef: GeorefConfig =
        overlay(path, text, "georef", &GeorefConfig::default(), &file.georef)?;
    let detect: DetectConfig = overlay(path, text, "detect", &preset.config(), &file.detect)?;
    cluster::mass::MassModel::new(&detect.mass).map_err(|e| merr(format!("[detect.mass]: {e}")))?;
    let canopy: CanopyConfig =
        overlay(path, text, "canopy", &CanopyConfig::default(), &file.canopy)?;
    let yield_model: YieldConfig = overlay(
        path,
        text,
        "yield",
        &YieldConfig::default(),
        &file.yield_model,
    )?;
    if file.rows.is_empty() {
        return Err(merr("no [[row]]: expected at least one row".into()));
    }
    let exists = |what: String, p: &Path, dir_ok: bool| -> Result<PathBuf> {
        let full = dir.join(p);
        let ok = if dir_ok {
            full.exists()
        } else {
            full.is_file()
        };
        if ok {
            Ok(full)
        } else {
            let shown = p.to_string_lossy();
            let line = line_of_value(text, &shown)
                .map(|l| format!(" (line {l})"))
                .unwrap_or_default();
            Err(merr(format!(
                "{what} = {shown:?}{line}: no such {} {}",
                if dir_ok { "file or folder" } else { "file" },
                full.display()
            )))
        }
    };
    let mut rows = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for (ri, r) in file.rows.iter().enumerate() {
        let rn = format!("[[row]] {} (id {:?})", ri + 1, r.id);
        if r.id.is_empty()
            || !r
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            || r.id.starts_with('.')
        {
            return Err(merr(format!(
                "{rn}: id: expected letters, digits, `_`, `-` or `.` (it names a folder)"
            )));
        }
        if !seen.insert(r.id.clone()) {
            return Err(merr(format!("{rn}: id: used by an earlier row")));
        }
        if r.passes.is_empty() {
            return Err(merr(format!(
                "{rn}: no [[row.pass]]: expected at least one pass"
            )));
        }
        let trees = if r.trees == "auto" {
            Trees::Auto
        } else {
            Trees::File(exists(format!("{rn} trees"), Path::new(&r.trees), false)?)
        };
        let gt = match &r.gt {
            Some(g) => Some(exists(format!("{rn} gt"), g, true)?),
            None => None,
        };
        let field_counts = match &r.field_counts {
            Some(f) => Some(exists(format!("{rn} field_counts"), f, false)?),
            None => None,
        };
        let mut passes = Vec::new();
        for (pi, p) in r.passes.iter().enumerate() {
            let pn = format!("{rn} pass {}", pi + 1);
            let capture = exists(format!("{pn} capture"), &p.capture, false)?;
            let ext = capture
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            if !matches!(ext.as_str(), "pcap" | "pcapng" | "mcap") {
                return Err(merr(format!(
                    "{pn} capture = {:?}: expected a .pcap, .pcapng or .mcap capture",
                    p.capture.to_string_lossy()
                )));
            }
            let gnss = exists(format!("{pn} gnss"), &p.gnss, false)?;
            let mut g: GeorefConfig = overlay(path, text, "row.pass.georef", &georef, &p.georef)?;
            if let Some(name) = &p.preset {
                g.apply_preset(name)
                    .map_err(|e| merr(format!("{pn} preset: {e}")))?;
            }
            match &p.lever_arm {
                Some(LeverArm::Name(n)) => {
                    g.lever_arm_m = georef::mount::parse_lever_arm(n).ok_or_else(|| {
                        merr(format!(
                            "{pn} lever_arm = {n:?}: expected h1, h2, grap-mtls or [x, y, z] metres"
                        ))
                    })?;
                }
                Some(LeverArm::Xyz(v)) => g.lever_arm_m = *v,
                None => {}
            }
            g.validate()
                .map_err(|e| merr(format!("{pn} georef: {e}")))?;
            passes.push(Pass {
                capture,
                gnss,
                side: p.side.clone().unwrap_or_else(|| (pi + 1).to_string()),
                georef: g,
            });
        }
        rows.push(Row {
            id: r.id.clone(),
            trees,
            gt,
            field_counts,
            passes,
        });
    }
    Ok(Manifest {
        path: path.to_path_buf(),
        name: file.orchard.name,
        decode,
        detect,
        canopy,
        yield_model,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("a.pcap"), b"x").unwrap();
        std::fs::write(d.path().join("a.txt"), b"x").unwrap();
        d
    }

    const GOOD: &str = "[orchard]\nname = \"t\"\n\n[georef.gnss]\nutm_zone = \"31N\"\n\n\
        [[row]]\nid = \"r1\"\n\n[[row.pass]]\ncapture = \"a.pcap\"\ngnss = \"a.txt\"\n\
        lever_arm = \"h2\"\nside = \"E\"\n";

    #[test]
    fn resolves_paths_and_overlays() {
        let d = setup();
        let m = parse(&d.path().join("o.toml"), GOOD).unwrap();
        assert_eq!(m.rows.len(), 1);
        let p = &m.rows[0].passes[0];
        assert_eq!(p.capture, d.path().join("a.pcap"));
        assert_eq!(p.georef.lever_arm_m, georef::mount::LEVER_ARM_H2_M);
        assert_eq!(p.georef.gnss.utm_zone.as_deref(), Some("31N"));
        assert_eq!(m.rows[0].trees, Trees::Auto);
        assert_eq!(m.detect, Preset::Transfer.config());
    }

    #[test]
    fn unknown_key_names_file_key_and_line() {
        let d = setup();
        let text = GOOD.replace("side = \"E\"", "side = \"E\"\nlevr_arm = 1");
        let e = parse(&d.path().join("o.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("o.toml"), "{e}");
        assert!(e.contains("levr_arm"), "{e}");
        assert!(e.contains("line 15"), "{e}");
        // In a stage section (overlay).
        let text = GOOD.replace("utm_zone = \"31N\"", "utm_zone = \"31N\"\nsmoth = 3");
        let e = parse(&d.path().join("o.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("[georef]") && e.contains("smoth"), "{e}");
        assert!(e.contains("line 6"), "{e}");
    }

    #[test]
    fn missing_file_names_key_and_path() {
        let d = setup();
        let text = GOOD.replace("a.pcap", "gone.pcap");
        let e = parse(&d.path().join("o.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("capture") && e.contains("gone.pcap"), "{e}");
        assert!(e.contains("line 11"), "{e}");
    }

    #[test]
    fn the_readme_example_resolves() {
        let readme = include_str!("../../../README.md");
        let after = readme
            .split_once("A manifest, by hand")
            .expect("the README's example manifest")
            .1;
        let text = after
            .split_once("```toml\n")
            .unwrap()
            .1
            .split_once("```")
            .unwrap()
            .0;
        let d = tempfile::tempdir().unwrap();
        let r = d.path().join("r01");
        std::fs::create_dir_all(r.join("annotations")).unwrap();
        for f in [
            "field_counts.csv",
            "east.pcap",
            "east.txt",
            "west.pcap",
            "west.txt",
        ] {
            std::fs::write(r.join(f), b"x").unwrap();
        }
        let m = parse(&d.path().join("orchard.toml"), text).unwrap();
        assert_eq!(m.rows[0].passes.len(), 2);
        let w = &m.rows[0].passes[1];
        assert_eq!(w.georef.lever_arm_m, [0.0, 0.3, 0.06]);
        assert_eq!(w.georef.time_offset_s, 0.02);
        assert_eq!(m.rows[0].passes[0].georef.time_offset_s, 0.0);
        assert_eq!(m.detect.mass.cultivar, "fuji");
    }

    #[test]
    fn duplicate_rows_and_bad_preset_are_errors() {
        let d = setup();
        let row = GOOD.split_once("[[row]]").unwrap().1;
        let text = format!("{GOOD}\n[[row]]{row}");
        let e = parse(&d.path().join("o.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("used by an earlier row"), "{e}");
        let text = GOOD.replace("name = \"t\"", "name = \"t\"\ndetect_preset = \"p9\"");
        let e = parse(&d.path().join("o.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("detect_preset"), "{e}");
    }
}
