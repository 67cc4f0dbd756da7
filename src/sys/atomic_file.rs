//! Replacing a file so that a reader, or a crash, sees the old bytes or the new ones and
//! never a mix: write a temporary file beside it, fsync it, rename it over the old one,
//! fsync the folder.

use anyhow::{Context, Result};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Replaces `path` with `bytes` atomically. On any failure (a full disk, say) the old file
/// is left as it was and the temporary file is removed.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically_with(path, bytes, |file, bytes| file.write_all(bytes))
}

/// [`write_atomically`] with the writing of the bytes into the temporary file given, so
/// that tests can make it fail part-way as a full disk would.
pub fn write_atomically_with(
    path: &Path,
    bytes: &[u8],
    write: impl FnOnce(&mut File, &[u8]) -> std::io::Result<()>,
) -> Result<()> {
    write_atomically_by(path, |file| Ok(write(file, bytes)?))
}

/// Replaces `path` atomically with what `write` writes into the temporary file, so that
/// large files can be streamed there rather than assembled in memory first. The temporary
/// file is open for reading too, so that a writer can go back over what it wrote.
pub fn write_atomically_by(path: &Path, write: impl FnOnce(&mut File) -> Result<()>) -> Result<()> {
    let temporary = temporary_path(path);
    let result = (|| -> Result<()> {
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&temporary)
            .with_context(|| format!("cannot create {}", temporary.display()))?;
        write(&mut file).with_context(|| format!("cannot write {}", temporary.display()))?;
        file.sync_all()
            .with_context(|| format!("cannot flush {} to disk", temporary.display()))?;
        drop(file);
        std::fs::rename(&temporary, path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                temporary.display(),
                path.display()
            )
        })?;
        // The rename is durable only once the folder's entry is on disk.
        if let Some(folder) = path.parent().filter(|p| !p.as_os_str().is_empty())
            && let Ok(folder) = File::open(folder)
        {
            let _ = folder.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

/// Checks before a long computation that its output `path` can be written later: creates
/// and removes a file in its folder (the temporary file [`write_atomically_by`] would use).
/// A missing or read-only folder, or a folder where the file should be, then costs nothing
/// instead of the whole render.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        anyhow::bail!("cannot write {}: it is a folder", path.display());
    }
    let temporary = temporary_path(path);
    File::create(&temporary).with_context(|| {
        format!(
            "cannot write {}: no file can be created in its folder",
            path.display()
        )
    })?;
    let _ = std::fs::remove_file(&temporary);
    Ok(())
}

/// `FILE.tmp-PID` beside `path`: in the same folder (a rename does not cross file systems)
/// and per process (two renders given the same path do not share a temporary file).
fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp-{}", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("a.bin");
        std::fs::write(&path, b"old").expect("write");
        write_atomically(&path, b"new bytes").expect("replaces");
        assert_eq!(std::fs::read(&path).expect("read"), b"new bytes");
        assert_eq!(std::fs::read_dir(dir.path()).expect("list").count(), 1);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("a.bin");
        std::fs::write(&path, b"old").expect("write");
        let error = write_atomically_with(&path, b"new bytes", |file, bytes| {
            file.write_all(&bytes[..3])?;
            Err(std::io::Error::from_raw_os_error(28)) // ENOSPC
        })
        .expect_err("the write fails");
        assert!(format!("{error:#}").contains("cannot write"), "{error:#}");
        assert_eq!(std::fs::read(&path).expect("read"), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).expect("list").count(), 1);
    }
}
