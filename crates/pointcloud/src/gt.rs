//! Ground truth: GRAP annotation TXT files (one file per fruit, rows `x y z`; the first row is the
//! centre, the box is the min/max of all rows — LFuji-air / Fuji-SfM, METHODS §1.3) and field
//! counts CSV (`tree,count`).

use crate::atomic;
use crate::error::{Error, Location, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One annotated fruit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GtFruit {
    /// Name (file stem of its annotation file).
    pub name: String,
    /// Centre (row 1) [m].
    pub center: [f64; 3],
    /// Box minimum over all rows [m].
    pub bbox_min: [f64; 3],
    /// Box maximum over all rows [m].
    pub bbox_max: [f64; 3],
}

impl GtFruit {
    /// True when `p` lies inside the box (inclusive).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.bbox_min[k] && p[k] <= self.bbox_max[k])
    }
}

/// Parses one annotation file's text.
pub fn parse_annotation(path: &Path, text: &str) -> Result<GtFruit> {
    let mut rows: Vec<[f64; 3]> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t
            .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
            .filter(|s| !s.is_empty())
            .collect();
        if fields.len() < 3 {
            return Err(Error::format(
                path,
                Location::Line(ln as u64 + 1),
                "3 numbers `x y z`",
                format!("{} field(s): {t:?}", fields.len()),
            ));
        }
        let mut p = [0.0; 3];
        for k in 0..3 {
            p[k] = fields[k]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::format(
                        path,
                        Location::Line(ln as u64 + 1),
                        "a finite number",
                        format!("{:?}", fields[k]),
                    )
                })?;
        }
        rows.push(p);
    }
    let Some(&center) = rows.first() else {
        return Err(Error::format(
            path,
            Location::None,
            "at least one row `x y z` (the centre)",
            "no rows",
        ));
    };
    let mut lo = center;
    let mut hi = center;
    for r in &rows {
        for k in 0..3 {
            lo[k] = lo[k].min(r[k]);
            hi[k] = hi[k].max(r[k]);
        }
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(GtFruit {
        name,
        center,
        bbox_min: lo,
        bbox_max: hi,
    })
}

/// Reads one annotation file.
pub fn read_annotation(path: &Path) -> Result<GtFruit> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_annotation(path, &text)
}

/// Reads one annotation file, or every `*.txt` annotation under a directory and its
/// sub-directories (the simulator and LFuji-style datasets keep one folder per tree), in sorted
/// path order. A directory without any annotation is an error: evaluating against zero fruit is
/// never what was meant.
pub fn read_annotations(path: &Path) -> Result<Vec<GtFruit>> {
    Ok(read_annotations_by_folder(path)?
        .into_iter()
        .map(|(_, g)| g)
        .collect())
}

/// Like [`read_annotations`], each fruit with the path of its folder relative to `path`, `/`
/// separated (`""` for files directly in `path` or when `path` is a file; `"Tree01"` for
/// `path/Tree01/fruit_0001.txt`) — the tree a fruit belongs to in per-tree layouts.
pub fn read_annotations_by_folder(path: &Path) -> Result<Vec<(String, GtFruit)>> {
    if path.is_file() {
        return Ok(vec![(String::new(), read_annotation(path)?)]);
    }
    let mut files = Vec::new();
    collect_txt(path, &mut files)?;
    if files.is_empty() {
        return Err(Error::Format {
            path: path.to_path_buf(),
            location: crate::error::Location::None,
            expected: "GRAP annotation *.txt files in the folder or its sub-folders".into(),
            found: "none".into(),
        });
    }
    files.sort();
    files
        .iter()
        .map(|p| {
            let folder = p
                .parent()
                .and_then(|d| d.strip_prefix(path).ok())
                .map(|d| {
                    d.components()
                        .map(|c| c.as_os_str().to_string_lossy().into_owned())
                        .collect::<Vec<_>>()
                        .join("/")
                })
                .unwrap_or_default();
            Ok((folder, read_annotation(p)?))
        })
        .collect()
}

fn collect_txt(dir: &Path, out: &mut Vec<std::path::PathBuf>) -> Result<()> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for e in rd {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        if p.is_dir() {
            collect_txt(&p, out)?;
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("txt")) {
            out.push(p);
        }
    }
    Ok(())
}

/// Writes one annotation file: the centre, then the 8 box corners, atomically.
pub fn write_annotation(path: &Path, fruit: &GtFruit) -> Result<()> {
    atomic::write_with(path, |w| {
        let c = fruit.center;
        writeln!(w, "{:.4} {:.4} {:.4}", c[0], c[1], c[2])?;
        for corner in 0..8 {
            let pick = |k: usize| {
                if corner >> k & 1 == 0 {
                    fruit.bbox_min[k]
                } else {
                    fruit.bbox_max[k]
                }
            };
            writeln!(w, "{:.4} {:.4} {:.4}", pick(0), pick(1), pick(2))?;
        }
        Ok(())
    })
}

/// Field counts per tree (`tree,count` CSV, header optional).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FieldCounts {
    /// `(tree name, fruits counted in the field)` in file order.
    pub trees: Vec<(String, u32)>,
}

impl FieldCounts {
    /// Parses `tree,count` rows; a first row whose count is not a number is a header.
    pub fn parse(path: &Path, text: &str) -> Result<Self> {
        let mut trees = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let mut it = t.split(',').map(str::trim);
            let (Some(name), Some(count)) = (it.next(), it.next()) else {
                return Err(Error::format(
                    path,
                    Location::Line(ln as u64 + 1),
                    "`tree,count`",
                    format!("{t:?}"),
                ));
            };
            match count.parse::<u32>() {
                Ok(c) => trees.push((name.to_string(), c)),
                Err(_) if trees.is_empty() && ln == 0 => continue,
                Err(_) => {
                    return Err(Error::format(
                        path,
                        Location::Line(ln as u64 + 1),
                        "a non-negative integer count",
                        format!("{count:?}"),
                    ));
                }
            }
        }
        Ok(FieldCounts { trees })
    }

    /// Reads a field counts CSV.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(path, &text)
    }

    /// Writes `tree,count` with a header, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        atomic::write_with(path, |w| {
            writeln!(w, "tree,count")?;
            for (t, c) in &self.trees {
                writeln!(w, "{t},{c}")?;
            }
            Ok(())
        })
    }

    /// The count of `tree`.
    pub fn get(&self, tree: &str) -> Option<u32> {
        self.trees.iter().find(|(t, _)| t == tree).map(|(_, c)| *c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annotations_are_read_from_per_tree_folders_and_an_empty_folder_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let fruit = |name: &str, x: f64| GtFruit {
            name: name.into(),
            center: [x, 0.0, 1.0],
            bbox_min: [x - 0.04, -0.04, 0.96],
            bbox_max: [x + 0.04, 0.04, 1.04],
        };
        for (tree, x) in [("Tree02", 2.0), ("Tree01", 1.0)] {
            std::fs::create_dir(dir.path().join(tree)).unwrap();
            write_annotation(
                &dir.path().join(tree).join("fruit_0001.txt"),
                &fruit("a", x),
            )
            .unwrap();
        }
        write_annotation(&dir.path().join("loose.txt"), &fruit("b", 0.0)).unwrap();
        let by = read_annotations_by_folder(dir.path()).unwrap();
        let trees: Vec<(&str, f64)> = by.iter().map(|(t, g)| (t.as_str(), g.center[0])).collect();
        assert_eq!(trees, [("Tree01", 1.0), ("Tree02", 2.0), ("", 0.0)]);
        assert_eq!(read_annotations(dir.path()).unwrap().len(), 3);
        let empty = tempfile::tempdir().unwrap();
        let e = read_annotations(empty.path()).unwrap_err().to_string();
        assert!(e.contains("annotation") && e.contains("found none"), "{e}");
    }

    #[test]
    fn annotation_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let f = GtFruit {
            name: "apple_001".into(),
            center: [1.0, 2.0, 3.0],
            bbox_min: [0.96, 1.96, 2.96],
            bbox_max: [1.04, 2.04, 3.04],
        };
        let p = dir.path().join("apple_001.txt");
        write_annotation(&p, &f).unwrap();
        let back = read_annotations(dir.path()).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].name, "apple_001");
        for k in 0..3 {
            assert!((back[0].bbox_min[k] - f.bbox_min[k]).abs() < 1e-9);
        }
        assert!(back[0].contains([1.0, 2.0, 3.0]));
    }

    #[test]
    fn annotation_errors_name_line() {
        let e = parse_annotation(Path::new("a.txt"), "1 2 3\n1 x 3\n").unwrap_err();
        assert!(e.to_string().contains("a.txt, line 2"), "{e}");
    }

    #[test]
    fn field_counts_with_header() {
        let fc =
            FieldCounts::parse(Path::new("f.csv"), "tree,count\nTree01,139\nTree02,106\n").unwrap();
        assert_eq!(fc.get("Tree02"), Some(106));
        assert!(FieldCounts::parse(Path::new("f.csv"), "tree,count\nTree01,abc\n").is_err());
    }
}
