//! Durable, atomic file writes: every file the project writes goes through here. The content goes
//! to a uniquely named temporary file in the target's own directory, is flushed to disk (fsync),
//! renamed over the target, and the directory is flushed too; on any error the temporary file is
//! removed and the target is left as it was.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The environment variable of the kill-point test hook: `HYQ_GPU_KILL_AT_FILE_OP=N` aborts the
/// process (no destructor runs, as under kill -9) at the N-th (from 0) kill point. Every write has
/// two: before its rename (the temporary file written, the target as it was) and after it (before
/// the directory is flushed). Unset, nothing happens.
pub const KILL_AT_ENV: &str = "HYQ_GPU_KILL_AT_FILE_OP";

/// Counts kill points and aborts at the one `KILL_AT_ENV` names.
pub(crate) fn kill_point() {
    static AT: OnceLock<Option<usize>> = OnceLock::new();
    static SEEN: AtomicUsize = AtomicUsize::new(0);
    if let Some(at) = *AT.get_or_init(|| std::env::var(KILL_AT_ENV).ok()?.parse().ok())
        && SEEN.fetch_add(1, Ordering::SeqCst) == at
    {
        std::process::abort();
    }
}

/// Writes `bytes` to `path` atomically and durably.
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |_, file| file.write_all(bytes))
}

/// Writes `path` atomically and durably with `fill`, which gets the temporary file and its path
/// (the path ends in the target's extension, for writers that choose a format by it).
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&Path, &mut File) -> io::Result<()>,
) -> io::Result<()> {
    write_temporary_and_rename(path, fill).map_err(plain)
}

/// `e` without the temporary file's name that tempfile appends ("... at path \".x.tmp\""): the
/// caller's message names the target, and the temporary file is gone.
fn plain(e: io::Error) -> io::Error {
    let text = e.to_string();
    match text.split_once(" at path \"") {
        Some((cause, _)) if e.raw_os_error().is_none() => {
            io::Error::new(e.kind(), cause.to_string())
        }
        _ => e,
    }
}

fn write_temporary_and_rename(
    path: &Path,
    fill: impl FnOnce(&Path, &mut File) -> io::Result<()>,
) -> io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let suffix = match path.extension() {
        Some(ext) => format!(".tmp.{}", ext.to_string_lossy()),
        None => ".tmp".to_string(),
    };
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(&suffix);
    // A result file is as readable as any other file its user creates (0666 less the umask), not
    // the owner's alone as tempfile's are: collaborators on a cluster read and merge it.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir)?;
    let tmp_path = tmp.path().to_path_buf();
    fill(&tmp_path, tmp.as_file_mut())?;
    tmp.as_file_mut().flush()?;
    tmp.as_file().sync_all()?;
    kill_point();
    tmp.persist(path).map_err(|e| e.error)?;
    kill_point();
    sync_dir(dir)
}

/// Removes the temporary files that a killed writer left in `dir` (named `.NAME.XXXXXX.tmp[.ext]`
/// by [`write_with`]); errors are ignored (a file another process removed first is gone anyway).
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if is_temporary(&name) && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Whether `name` is a temporary file of [`write_with`] (`.NAME.XXXXXX.tmp[.ext]`).
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && (name.ends_with(".tmp") || name.rsplit_once(".tmp.").is_some())
}

/// Flushes the directory that holds `path` (a rename of `path`) to disk.
pub fn sync_parent(path: &Path) -> io::Result<()> {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => sync_dir(p),
        _ => sync_dir(Path::new(".")),
    }
}

/// Flushes a directory's entries (the rename) to disk.
fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}
