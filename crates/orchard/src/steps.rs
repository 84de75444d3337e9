//! Resumable steps: each step's outputs live in `OUT/steps/<row>/<step>/`, filed under a key.
//!
//! ```text
//! key = SHA-256( "fruitcloud-orchard-step 1", fruitcloud version, step name,
//!                the step's resolved configuration (JSON),
//!                for each input file: its label and the SHA-256 of its bytes,
//!                the keys of the steps it depends on )
//! ```
//!
//! A step runs in `OUT/steps/<row>/.<step>.tmp/` (a leftover of a killed run is removed first);
//! when its outputs are complete the folder gets `outputs.json` (every file with its size) and,
//! last, the `key` file, and is renamed to `<step>/` in one `rename`. A later run reuses the
//! folder when its `key` holds the step's key and every file of `outputs.json` is there with its
//! size; anything else (no folder, another key, a missing or truncated output, a half-written
//! temporary folder) runs the step again. A run killed at any point therefore leaves either a
//! complete step or none, and the rerun gives the bytes of a clean run.

use crate::error::{Error, Result};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The version that goes into every key: a new fruitcloud reruns every step.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Hex SHA-256 of a file's bytes, streamed.
pub fn file_digest(path: &Path) -> Result<String> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Files under `dir` (recursively), relative with `/`, sorted.
pub fn list_files(dir: &Path) -> Result<Vec<String>> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) -> Result<()> {
        for e in std::fs::read_dir(d).map_err(|e| Error::io(d, e))? {
            let p = e.map_err(|e| Error::io(d, e))?.path();
            if p.is_dir() {
                walk(root, &p, out)?;
            } else if let Ok(rel) = p.strip_prefix(root) {
                out.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out)?;
    out.sort();
    Ok(out)
}

/// What goes into a step's key.
#[derive(Debug, Clone, Default)]
pub struct KeyInputs {
    /// The step's resolved configuration.
    pub config: serde_json::Value,
    /// `(label, file)`: every file the step reads that no other step made (a folder: all its
    /// files, in name order).
    pub files: Vec<(String, PathBuf)>,
    /// Keys of the steps whose outputs it reads.
    pub deps: Vec<String>,
}

/// The key of `step` over `inputs` (see the module docs).
pub fn step_key(step: &str, inputs: &KeyInputs) -> Result<String> {
    let mut h = Sha256::new();
    h.update(b"fruitcloud-orchard-step 1\n");
    h.update(format!("version {VERSION}\nstep {step}\n").as_bytes());
    h.update(b"config ");
    h.update(inputs.config.to_string().as_bytes());
    h.update(b"\n");
    for (label, path) in &inputs.files {
        if path.is_dir() {
            for rel in list_files(path)? {
                let d = file_digest(&path.join(&rel))?;
                h.update(format!("input {label}/{rel} {d}\n").as_bytes());
            }
        } else {
            let d = file_digest(path)?;
            h.update(format!("input {label} {d}\n").as_bytes());
        }
    }
    for d in &inputs.deps {
        h.update(format!("dep {d}\n").as_bytes());
    }
    Ok(hex(&h.finalize()))
}

/// Where the steps are kept: `OUT/steps`.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
}

/// A step's outcome.
#[derive(Debug, Clone)]
pub struct StepDone {
    /// Its folder.
    pub dir: PathBuf,
    /// Its key.
    pub key: String,
    /// Reused (no work done).
    pub reused: bool,
    /// Seconds spent (hashing the inputs included; ~0 when reused).
    pub seconds: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Outputs {
    files: Vec<(String, u64)>,
}

impl Store {
    /// The store under `out_dir/steps`.
    pub fn new(out_dir: &Path) -> Store {
        Store {
            root: out_dir.join("steps"),
        }
    }

    /// The folder of `step` of `group` (a row id, or `_orchard`).
    pub fn dir(&self, group: &str, step: &str) -> PathBuf {
        self.root.join(group).join(step)
    }

    /// True when the folder holds a complete step of `key`.
    fn complete(dir: &Path, key: &str) -> bool {
        let Ok(k) = std::fs::read_to_string(dir.join("key")) else {
            return false;
        };
        if k.trim() != key {
            return false;
        }
        let Ok(text) = std::fs::read_to_string(dir.join("outputs.json")) else {
            return false;
        };
        let Ok(o) = serde_json::from_str::<Outputs>(&text) else {
            return false;
        };
        o.files.iter().all(|(rel, size)| {
            std::fs::metadata(dir.join(rel)).is_ok_and(|m| m.is_file() && m.len() == *size)
        })
    }

    /// Runs `step` of `group` unless a complete folder of its key is there (or `force`):
    /// `work` fills the temporary folder it is given.
    pub fn run(
        &self,
        group: &str,
        step: &str,
        inputs: &KeyInputs,
        force: bool,
        work: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<StepDone> {
        let t0 = Instant::now();
        let key = step_key(step, inputs)?;
        let dir = self.dir(group, step);
        if !force && Self::complete(&dir, &key) {
            return Ok(StepDone {
                dir,
                key,
                reused: true,
                seconds: t0.elapsed().as_secs_f64(),
            });
        }
        let parent = self.root.join(group);
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let tmp = parent.join(format!(".{step}.tmp"));
        remove_dir(&tmp)?;
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        work(&tmp)?;
        let mut files = Vec::new();
        for rel in list_files(&tmp)? {
            let p = tmp.join(&rel);
            let m = std::fs::metadata(&p).map_err(|e| Error::io(&p, e))?;
            files.push((rel, m.len()));
        }
        let o = serde_json::to_string_pretty(&Outputs { files }).expect("plain data");
        pointcloud::atomic::write_bytes(tmp.join("outputs.json"), o.as_bytes())?;
        // The marker last: a folder without it is never reused.
        pointcloud::atomic::write_bytes(tmp.join("key"), format!("{key}\n").as_bytes())?;
        remove_dir(&dir)?;
        std::fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, e))?;
        Ok(StepDone {
            dir,
            key,
            reused: false,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }
}

fn remove_dir(d: &Path) -> Result<()> {
    match std::fs::remove_dir_all(d) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(d, e)),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reuses_only_complete_steps_of_the_same_key() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("in.txt");
        std::fs::write(&input, b"one").unwrap();
        let store = Store::new(&d.path().join("out"));
        let inputs = KeyInputs {
            config: serde_json::json!({"a": 1}),
            files: vec![("in".into(), input.clone())],
            deps: vec![],
        };
        let write = |dir: &Path| -> Result<()> {
            std::fs::write(dir.join("o.txt"), b"result").unwrap();
            Ok(())
        };
        let a = store.run("r", "s", &inputs, false, write).unwrap();
        assert!(!a.reused);
        let b = store.run("r", "s", &inputs, false, write).unwrap();
        assert!(b.reused);
        assert_eq!(a.key, b.key);
        // A truncated output reruns the step.
        std::fs::write(a.dir.join("o.txt"), b"res").unwrap();
        assert!(!store.run("r", "s", &inputs, false, write).unwrap().reused);
        // Changed input contents → another key.
        std::fs::write(&input, b"two").unwrap();
        let c = store.run("r", "s", &inputs, false, write).unwrap();
        assert!(!c.reused);
        assert_ne!(c.key, a.key);
        // Another configuration → another key; force reruns.
        let mut other = inputs.clone();
        other.config = serde_json::json!({"a": 2});
        assert_ne!(step_key("s", &other).unwrap(), c.key);
        assert!(!store.run("r", "s", &inputs, true, write).unwrap().reused);
        // A failed step leaves its temporary folder, which the next run removes.
        let fail = |_: &Path| -> Result<()> { Err(Error::Parameter("boom".into())) };
        assert!(store.run("r", "t", &inputs, false, fail).is_err());
        assert!(d.path().join("out/steps/r/.t.tmp").exists());
        assert!(!store.run("r", "t", &inputs, false, write).unwrap().reused);
        assert!(!d.path().join("out/steps/r/.t.tmp").exists());
    }
}
