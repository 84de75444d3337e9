//! Crash safety of outputs: `fruitcloud convert` (and `decode`) are SIGKILLed while writing a
//! large output; the destination is then either the old file, byte for byte, or absent — or, if
//! the kill landed after the atomic rename, the complete new file — never a truncated one. A
//! SIGKILLed process cannot clean up: what it leaves is its hidden temporary file
//! `.<name>.<random>.tmp` beside the destination, which the next run neither reads nor trips
//! over (it succeeds and writes a complete file), and which the directory readers skip (they
//! select files by extension).

use pointcloud::{Frame, PointCloud};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A cloud big enough that writing it takes a while even in an optimised build.
fn big_cloud(n: usize) -> PointCloud {
    let xyz: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let f = i as f32;
            [(f * 0.001).sin() * 5.0, f * 1e-5, (f * 0.37).cos()]
        })
        .collect();
    let mut c = PointCloud::from_xyz(Frame::Local, xyz);
    c.reflectance = Some((0..n).map(|i| (i % 100) as f32).collect());
    c.time = Some((0..n).map(|i| i as f64 * 1e-6).collect());
    c
}

/// Temporary files of `dest`'s atomic writer in its directory.
fn temp_files(dest: &Path) -> Vec<PathBuf> {
    let name = dest.file_name().unwrap().to_str().unwrap();
    let prefix = format!(".{name}.");
    std::fs::read_dir(dest.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_str().unwrap();
            n.starts_with(&prefix) && n.ends_with(".tmp")
        })
        .collect()
}

/// Starts `args`, waits until its temporary output holds at least `min_bytes`, SIGKILLs it.
/// Returns whether the kill came while the writer was still running (the process had not
/// exited on its own).
fn kill_mid_write(args: &[&std::ffi::OsStr], dest: &Path, min_bytes: u64) -> bool {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn fruitcloud");
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            // Finished before we could kill it.
            assert!(status.success(), "{args:?} failed on its own: {status}");
            return false;
        }
        let grown = temp_files(dest)
            .iter()
            .any(|t| std::fs::metadata(t).is_ok_and(|m| m.len() >= min_bytes));
        if grown {
            child.kill().expect("SIGKILL"); // std's kill is SIGKILL on Unix
            let status = child.wait().unwrap();
            use std::os::unix::process::ExitStatusExt;
            return status.signal() == Some(9);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no temporary output appeared for {args:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// After a kill: `dest` is `old` (or absent when there was none), or a complete cloud of
/// `n` points.
fn assert_old_or_complete(dest: &Path, old: Option<&[u8]>, n: usize) {
    match std::fs::read(dest) {
        Err(_) => assert!(old.is_none(), "the old {} vanished", dest.display()),
        Ok(bytes) if Some(bytes.as_slice()) == old => {}
        Ok(_) => {
            let c = pointcloud::io::read(dest, None)
                .unwrap_or_else(|e| panic!("{} is neither old nor complete: {e}", dest.display()));
            assert_eq!(c.len(), n, "{} is a complete new file", dest.display());
        }
    }
}

fn convert_case(out_name: &str, min_bytes: u64) {
    let dir = tempfile::tempdir().unwrap();
    let n = 3_000_000;
    let input = dir.path().join("big.ply");
    pointcloud::io::write(&input, &big_cloud(n), None).unwrap();
    let dest = dir.path().join(out_name);
    let args = |d: &Path| -> Vec<std::ffi::OsString> {
        vec![
            "convert".into(),
            input.clone().into(),
            d.as_os_str().to_owned(),
        ]
    };

    // 1. No old file: after the kill the destination is absent (or complete).
    let a = args(&dest);
    let a: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
    let killed = kill_mid_write(&a, &dest, min_bytes);
    assert_old_or_complete(&dest, None, n);
    let landed1 = killed && !dest.exists();
    if landed1 {
        assert_eq!(temp_files(&dest).len(), 1, "the killed writer's temp file");
    }

    // 2. An old file: after the kill it is intact, byte for byte (or the new one, complete).
    let small = PointCloud::from_xyz(Frame::Local, vec![[1.0, 2.0, 3.0]; 10]);
    let _ = std::fs::remove_file(&dest);
    pointcloud::io::write(&dest, &small, None).unwrap();
    let old = std::fs::read(&dest).unwrap();
    let killed = kill_mid_write(&a, &dest, min_bytes);
    assert_old_or_complete(&dest, Some(&old), n);
    let landed2 = killed && std::fs::read(&dest).unwrap() == old;
    assert!(
        landed1 || landed2,
        "the kill never landed mid-write: enlarge the input"
    );

    // 3. The next run does not trip over the leftovers: it succeeds and publishes a complete
    //    file; the stale temp files are hidden and end in `.tmp`.
    let stale = temp_files(&dest);
    let st = Command::new(env!("CARGO_BIN_EXE_fruitcloud"))
        .args(&a)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success(), "the next run succeeds");
    let c = pointcloud::io::read(&dest, None).unwrap();
    assert_eq!(c.len(), n);
    for t in &stale {
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(name.starts_with('.') && name.ends_with(".tmp"), "{name}");
    }
    // Readers that list a directory select by extension: a stale annotation temp file is skipped.
    let gt = dir.path().join("gt");
    std::fs::create_dir(&gt).unwrap();
    let fruit = pointcloud::GtFruit {
        name: "fruit_0001".into(),
        center: [1.0, 2.0, 3.0],
        bbox_min: [0.9, 1.9, 2.9],
        bbox_max: [1.1, 2.1, 3.1],
    };
    pointcloud::gt::write_annotation(&gt.join("fruit_0001.txt"), &fruit).unwrap();
    std::fs::write(gt.join(".fruit_0002.txt.Ab12Cd.tmp"), b"1.0 2.0").unwrap();
    assert_eq!(pointcloud::gt::read_annotations(&gt).unwrap(), vec![fruit]);
}

#[test]
fn convert_to_las_killed_mid_write_leaves_old_or_no_file() {
    convert_case("out.las", 1 << 20);
}

#[test]
fn convert_to_text_killed_mid_write_leaves_old_or_no_file() {
    convert_case("out.txt", 1 << 20);
}
