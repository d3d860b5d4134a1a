//! `optimize --force` over an existing run: the new run is built in a sibling directory
//! (`.NAME.replacing`) and swapped in only once its first checkpoint is safely on disk, so a kill,
//! a full disk or a bad task at any moment before the swap leaves the old run as it was. After the
//! swap every file of the old run goes with its directory.

use std::io;
use std::path::{Path, PathBuf};

use crate::run::{RUN_FILES, RunError, RunLock, lock};

/// The sibling directory a forced run is built in before it replaces `dir`.
pub fn staging_dir(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    dir.with_file_name(format!(".{name}.replacing"))
}

/// Refuses to replace a directory that holds anything but a run's files: `--force` swaps the
/// whole directory out, and must not take a user's other files with it.
pub fn check_only_run_files(dir: &Path) -> Result<(), RunError> {
    let entries = std::fs::read_dir(dir).map_err(|e| RunError::Corrupt {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let ours = RUN_FILES.contains(&name.as_str())
            || name == "plots"
            || name == crate::run::files::ROBOT_MESHES
            || name == lock::LOCK_FILE
            || (crate::durable::is_temporary(&name) && e.file_type().is_ok_and(|t| t.is_file()));
        if !ours {
            return Err(RunError::NotOnlyARun {
                dir: dir.to_path_buf(),
                name,
            });
        }
    }
    Ok(())
}

/// The directory a forced run is being built in, locked; removed on drop unless swapped in.
#[derive(Debug)]
pub struct Staging {
    pub dir: PathBuf,
    lock: Option<RunLock>,
    swapped: bool,
}

/// Whether `dir` can be replaced by a sibling: it must have a name of its own (not `.` or `..`),
/// not be a symlink, and not hold the working directory (which a swap would leave inside the
/// removed old run).
fn can_stage_beside(dir: &Path) -> bool {
    let named = matches!(
        dir.components().next_back(),
        Some(std::path::Component::Normal(_))
    );
    let link = std::fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink());
    let holds_cwd = match (std::fs::canonicalize(dir), std::env::current_dir()) {
        (Ok(d), Ok(cwd)) => cwd.starts_with(d),
        _ => true,
    };
    named && !link && !holds_cwd
}

impl Staging {
    /// Creates the staging directory beside `dir` (removing one a killed `--force` left: the
    /// caller holds `dir`'s lock, so no live process is building in it) and locks it. None where
    /// `dir` cannot be staged beside (see [`can_stage_beside`], or a parent directory this
    /// process may not write): the caller then replaces the old run in place.
    pub fn create(dir: &Path) -> Result<Option<Self>, RunError> {
        if !can_stage_beside(dir) {
            return Ok(None);
        }
        let staging = staging_dir(dir);
        remove_leftover(dir);
        match std::fs::create_dir(&staging) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::PermissionDenied => return Ok(None),
            Err(source) => {
                return Err(RunError::Write {
                    path: staging,
                    source,
                });
            }
        }
        let mut s = Self {
            dir: staging,
            lock: None,
            swapped: false,
        };
        s.lock = Some(RunLock::acquire(&s.dir)?);
        Ok(Some(s))
    }

    /// Puts the staged run in `dir`'s place and removes the old run. Where the two directories
    /// cannot be exchanged (another file system, a mount point, no `RENAME_EXCHANGE`), the old
    /// run's files are removed and the staged ones moved into `dir` instead. Returns the lock the
    /// new run's `.lock` now holds (after an exchange: the staged directory's, which moved with
    /// it; the caller must keep it, its own lock of `dir` being on the old run's).
    pub fn swap_into(mut self, dir: &Path) -> Result<Option<RunLock>, RunError> {
        let io = |source| RunError::Write {
            path: dir.to_path_buf(),
            source,
        };
        crate::durable::kill_point();
        match exchange(&self.dir, dir) {
            Ok(()) => {
                self.swapped = true;
                // The swap is done; a failure to flush it only risks the rename after a power
                // cut, and the next checkpoint's write flushes the directory again.
                let _ = crate::durable::sync_parent(dir);
                crate::durable::kill_point();
                // The old run now sits at the staging path.
                let _ = std::fs::remove_dir_all(&self.dir);
                Ok(self.lock.take())
            }
            Err(e) if exchange_unsupported(&e) => {
                clear_in_place(dir);
                for name in RUN_FILES {
                    let from = self.dir.join(name);
                    if from.exists() {
                        std::fs::rename(&from, dir.join(name)).map_err(io)?;
                    }
                }
                crate::durable::sync_parent(&dir.join("run.json")).map_err(io)?;
                Ok(None)
            }
            Err(e) => Err(io(e)),
        }
    }
}

/// Removes every file of the old run in `dir` (what `optimize` and the commands run on it
/// wrote), for a `--force` that cannot build beside it.
pub fn clear_in_place(dir: &Path) {
    for name in RUN_FILES {
        let _ = std::fs::remove_file(dir.join(name));
    }
    let _ = std::fs::remove_dir_all(dir.join("plots"));
    let _ = std::fs::remove_dir_all(dir.join(crate::run::files::ROBOT_MESHES));
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.swapped {
            self.lock = None;
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Removes what a `--force` killed before or during its swap left beside `dir` (call only with
/// `dir`'s lock held).
pub fn remove_leftover(dir: &Path) {
    let staging = staging_dir(dir);
    if staging.is_dir() {
        let _ = std::fs::remove_dir_all(&staging);
    }
}

/// Whether an exchange failed because the file system cannot do it (not a real failure).
fn exchange_unsupported(e: &io::Error) -> bool {
    #[cfg(target_os = "linux")]
    {
        matches!(
            e.raw_os_error(),
            Some(libc::EINVAL | libc::ENOSYS | libc::EXDEV | libc::EBUSY | libc::ENOTSUP)
        )
    }
    #[cfg(not(target_os = "linux"))]
    {
        e.kind() == io::ErrorKind::Unsupported
    }
}

/// Swaps two directories atomically (Linux `renameat2(RENAME_EXCHANGE)`).
fn exchange(staged: &Path, target: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::ffi::CString;
        use std::os::unix::ffi::OsStrExt;
        let a = CString::new(staged.as_os_str().as_bytes())?;
        let b = CString::new(target.as_os_str().as_bytes())?;
        // SAFETY: both paths are valid NUL-terminated strings for the call's duration.
        let rc = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                a.as_ptr(),
                libc::AT_FDCWD,
                b.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if rc == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (staged, target);
        Err(io::Error::from(io::ErrorKind::Unsupported))
    }
}
