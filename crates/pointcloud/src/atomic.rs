//! Atomic output files: write to a temporary file in the destination's directory, flush, fsync,
//! then rename over the destination. An interrupted write leaves either the old file or none,
//! never a truncated one.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A file being written atomically. Call [`AtomicFile::commit`] to publish it; dropping it without
/// committing removes the temporary file.
pub struct AtomicFile {
    dest: PathBuf,
    tmp: Option<tempfile::NamedTempFile>,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `dest` (its directory must exist).
    pub fn create(dest: impl AsRef<Path>) -> Result<Self> {
        let dest = dest.as_ref().to_path_buf();
        let tmp = temp_beside(&dest).map_err(|e| Error::io(&dest, e))?;
        let file = tmp.as_file().try_clone().map_err(|e| Error::io(&dest, e))?;
        Ok(AtomicFile {
            dest,
            tmp: Some(tmp),
            writer: Some(BufWriter::with_capacity(1 << 20, file)),
        })
    }

    /// The destination path.
    pub fn path(&self) -> &Path {
        &self.dest
    }

    /// The buffered writer of the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("writer present until commit")
    }

    /// Flushes, syncs and renames the temporary file over the destination.
    pub fn commit(mut self) -> Result<()> {
        let mut w = self.writer.take().expect("writer present until commit");
        w.flush().map_err(|e| Error::io(&self.dest, e))?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&self.dest, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&self.dest, e))?;
        drop(file);
        let tmp = self.tmp.take().expect("temp file present until commit");
        tmp.persist(&self.dest)
            .map_err(|e| Error::io(&self.dest, e.error))?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer().flush()
    }
}

/// A temporary file in `dest`'s directory, named `.<name>.XXXX.tmp`, with the permissions a plain
/// create of `dest` would give (the old file's, else 0644: temp files are created 0600, and
/// renaming one over the destination must not make the output private). For writers that need
/// a path of their own (e.g. SQLite): fill it, sync it, then `persist(dest)`.
pub fn temp_beside(dest: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !dir.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("the folder {} does not exist", dir.display()),
        ));
    }
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| {
            // tempfile's message ends with " at path <the temporary name>": the user named
            // the destination, not that name.
            let text = e.to_string();
            let text = text.split(" at path ").next().unwrap_or(&text).to_string();
            std::io::Error::new(
                e.kind(),
                format!("cannot create a file in {}: {text}", dir.display()),
            )
        })?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dest)
            .map(|m| m.permissions().mode() & 0o7777)
            .unwrap_or(0o644);
        let _ = tmp
            .as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode));
    }
    Ok(tmp)
}

/// Writes `bytes` to `dest` atomically.
pub fn write_bytes(dest: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(dest)?;
    f.writer()
        .write_all(bytes)
        .map_err(|e| Error::io(f.path().to_path_buf(), e))?;
    f.commit()
}

/// Writes a file atomically through a closure that fills the writer.
pub fn write_with<F>(dest: impl AsRef<Path>, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let mut f = AtomicFile::create(dest)?;
    let path = f.path().to_path_buf();
    fill(f.writer()).map_err(|e| Error::io(path, e))?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncommitted_write_leaves_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.writer().write_all(b"new but abandoned").unwrap();
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temp file removed"
        );
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let q = dir.path().join("fresh.txt");
            write_bytes(&q, b"x").unwrap();
            assert_eq!(
                std::fs::metadata(&q).unwrap().permissions().mode() & 0o777,
                0o644
            );
        }
    }

    #[test]
    fn a_missing_folder_is_named_once_without_the_temporary_name() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no-such-folder").join("x.las");
        let msg = AtomicFile::create(&p).err().unwrap().to_string();
        let folder = dir.path().join("no-such-folder");
        assert_eq!(
            msg,
            format!(
                "{}: the folder {} does not exist",
                p.display(),
                folder.display()
            )
        );
        assert!(!msg.contains(" at path "), "{msg}");
    }
}
