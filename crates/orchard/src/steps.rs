//! Resumable steps: each step's outputs live in `OUT/steps/<row>/<step>/`, filed under a key.
//!
//! ```text
//! key = SHA-256( "fruitcloud-orchard-step 1", fruitcloud version, step name,
//!                the step's resolved configuration (JSON),
//!                for each input file: its label and the SHA-256 of its bytes,
//!                the keys of the steps it depends on )
//! ```
//!
//! A step runs in a temporary folder of its own beside its final one,
//! `OUT/steps/<row>/.<step>.tmp-<host>-<pid>-<n>/`; when its outputs are complete the folder gets
//! `outputs.json` (every file with its size) and, last, the `key` file, and is renamed to
//! `<step>/` in one `rename`. A later run reuses the folder when its `key` holds the step's key
//! and every file of `outputs.json` is there with its size; anything else (no folder, another
//! key, a missing or truncated output) runs the step again. A run killed at any point therefore
//! leaves either a complete step or none, and the rerun gives the bytes of a clean run.
//!
//! Several processes (Dask workers on a shared filesystem) may run steps of one output folder at
//! the same time, even the same step: each writes only its own temporary folder; a finished step
//! never overwrites a complete folder of the same key (the first one in is kept — the bytes are
//! the same), and an older folder is renamed aside before the new one is renamed in, so a reader
//! sees the old complete folder, the new complete folder, or none. Temporary folders left by a
//! killed process are removed by the next run of the step: those of this host whose process is
//! gone, those of other hosts after [`STALE_AFTER`].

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
    pub fn complete(dir: &Path, key: &str) -> bool {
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
    /// `work` fills the temporary folder it is given (see the module docs for what several
    /// processes doing this at once see).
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
        remove_leftovers(&parent, step)?;
        let tag = unique_tag();
        let tmp = parent.join(format!(".{step}.tmp-{tag}"));
        std::fs::create_dir(&tmp).map_err(|e| Error::io(&tmp, e))?;
        // Removed on every way out but the rename (an error, a panic in `work`).
        let guard = RemoveOnDrop(Some(tmp.clone()));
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
        let done = StepDone {
            dir: dir.clone(),
            key: key.clone(),
            reused: false,
            seconds: 0.0,
        };
        let finished = |mut d: StepDone| {
            d.seconds = t0.elapsed().as_secs_f64();
            Ok(d)
        };
        // Another process finished the same step meanwhile: keep its folder (same bytes).
        if !force && Self::complete(&dir, &key) {
            return finished(done);
        }
        // An older folder (another key, incomplete, or --force) goes aside first: whoever reads
        // `dir` sees a complete folder or none, never a half-removed one.
        let old = parent.join(format!(".{step}.old-{tag}"));
        match std::fs::rename(&dir, &old) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&dir, e)),
        }
        let renamed = std::fs::rename(&tmp, &dir);
        let _ = std::fs::remove_dir_all(&old);
        match renamed {
            Ok(()) => {
                guard.disarm();
                finished(done)
            }
            // Another process renamed its folder in between ours going aside and ours coming in.
            Err(_) if Self::complete(&dir, &key) => finished(done),
            Err(e) => Err(Error::io(&dir, e)),
        }
    }
}

/// How long a temporary folder of another host is kept before a run of its step removes it.
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// Removes a folder when dropped, unless disarmed.
struct RemoveOnDrop(Option<PathBuf>);

impl RemoveOnDrop {
    fn disarm(mut self) {
        self.0 = None;
    }
}

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if let Some(d) = self.0.take() {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// This host's name as it goes into a step's temporary folder name (`[A-Za-z0-9._]`):
/// `.<step>.tmp-<host>-<pid>-<n>`.
pub fn host() -> String {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .or_else(|| std::env::var("COMPUTERNAME").ok())
            .unwrap_or_default();
        let h: String = raw
            .trim()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if h.is_empty() { "host".into() } else { h }
    })
    .clone()
}

/// `<host>-<pid>-<n>`: unique among the processes and threads writing one folder.
fn unique_tag() -> String {
    static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{}-{}-{n}", host(), std::process::id())
}

/// Whether process `pid` of this host still runs (`None`: cannot tell on this system).
fn alive(pid: u32) -> Option<bool> {
    if cfg!(target_os = "linux") {
        Some(Path::new("/proc").join(pid.to_string()).exists())
    } else {
        None
    }
}

/// Removes the temporary and set-aside folders of `step` in `parent` whose process is gone (see
/// the module docs). A folder another process is still writing is left alone.
fn remove_leftovers(parent: &Path, step: &str) -> Result<()> {
    let tmp_prefix = format!(".{step}.tmp");
    let old_prefix = format!(".{step}.old-");
    let entries = std::fs::read_dir(parent).map_err(|e| Error::io(parent, e))?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        if name.starts_with(&old_prefix) {
            // Set aside by a rename: nobody reads it by this name. Best effort: another process
            // may be removing it too.
            let _ = std::fs::remove_dir_all(&path);
            continue;
        }
        let Some(tag) = name.strip_prefix(&tmp_prefix) else {
            continue;
        };
        let stale = match tag.strip_prefix('-') {
            // `.<step>.tmp` of an older fruitcloud.
            None => tag.is_empty(),
            Some(tag) => {
                let mut parts = tag.rsplitn(3, '-');
                let (_n, pid, h) = (parts.next(), parts.next(), parts.next());
                let pid = pid.and_then(|p| p.parse::<u32>().ok());
                let ours = h == Some(host().as_str());
                let gone = match (ours, pid) {
                    (true, Some(pid)) if pid != std::process::id() => alive(pid) == Some(false),
                    _ => false,
                };
                gone || std::fs::metadata(&path)
                    .and_then(|m| m.modified())
                    .ok()
                    .and_then(|t| t.elapsed().ok())
                    .is_some_and(|age| age > STALE_AFTER)
            }
        };
        if stale {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
    Ok(())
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
        // A failed step removes its temporary folder.
        let fail = |_: &Path| -> Result<()> { Err(Error::Parameter("boom".into())) };
        assert!(store.run("r", "t", &inputs, false, fail).is_err());
        assert_eq!(
            temp_folders(&d.path().join("out/steps/r")),
            Vec::<String>::new()
        );
        assert!(!store.run("r", "t", &inputs, false, write).unwrap().reused);
    }

    fn temp_folders(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        v.sort();
        v
    }

    #[cfg(unix)]
    #[test]
    fn leftovers_of_gone_processes_are_removed_and_live_ones_kept() {
        let d = tempfile::tempdir().unwrap();
        let store = Store::new(d.path());
        let group = d.path().join("steps/r");
        std::fs::create_dir_all(&group).unwrap();
        // A process of this host that is gone (pid 2^31-1 never runs on Linux), an older
        // fruitcloud's name, a folder set aside, and a live writer (this process's parent).
        let gone = format!(".s.tmp-{}-{}-0", host(), i32::MAX);
        let live = format!(
            ".s.tmp-{}-{}-0",
            host(),
            std::os::unix::process::parent_id()
        );
        let other_host = ".s.tmp-elsewhere.example-77-0".to_string();
        for n in [
            &gone,
            &live,
            &other_host,
            &".s.tmp".to_string(),
            &".s.old-x-1-0".to_string(),
        ] {
            std::fs::create_dir_all(group.join(n)).unwrap();
            std::fs::write(group.join(n).join("half"), b"x").unwrap();
        }
        let inputs = KeyInputs::default();
        let s = store
            .run("r", "s", &inputs, false, |dir| {
                std::fs::write(dir.join("o"), b"1").map_err(|e| Error::io(dir, e))
            })
            .unwrap();
        assert!(!s.reused);
        let mut want = vec![live, other_host];
        want.sort();
        if cfg!(target_os = "linux") {
            assert_eq!(temp_folders(&group), want);
        }
        assert_eq!(std::fs::read(s.dir.join("o")).unwrap(), b"1");
    }

    #[test]
    fn the_same_step_run_at_once_by_many_writers_stays_complete() {
        let d = tempfile::tempdir().unwrap();
        let store = Store::new(d.path());
        let inputs = KeyInputs {
            config: serde_json::json!({"n": 1}),
            ..KeyInputs::default()
        };
        let payload: Vec<u8> = (0..200_000u32).flat_map(|i| i.to_le_bytes()).collect();
        let results: Vec<StepDone> = std::thread::scope(|sc| {
            let hs: Vec<_> = (0..8)
                .map(|i| {
                    let (store, inputs, payload) = (&store, &inputs, &payload);
                    sc.spawn(move || {
                        store
                            .run("r", "s", inputs, i % 3 == 0, |dir| {
                                std::fs::write(dir.join("big.bin"), payload)
                                    .map_err(|e| Error::io(dir, e))
                            })
                            .unwrap()
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let key = &results[0].key;
        assert!(results.iter().all(|r| &r.key == key));
        assert!(Store::complete(&store.dir("r", "s"), key));
        assert_eq!(
            std::fs::read(store.dir("r", "s").join("big.bin")).unwrap(),
            payload
        );
        assert_eq!(
            temp_folders(&d.path().join("steps/r")),
            Vec::<String>::new()
        );
    }
}
