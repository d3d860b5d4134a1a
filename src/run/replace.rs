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
    let entries = std::fs::read_dir(dir).map_err(|source| RunError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let ours = RUN_FILES.contains(&name.as_str())
            || name == "plots"
            || name == lock::LOCK_FILE
            || crate::durable::is_temporary(&name);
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

impl Staging {
    /// Creates the staging directory beside `dir` (removing one a killed `--force` left: the
    /// caller holds `dir`'s lock, so no live process is building in it) and locks it.
    pub fn create(dir: &Path) -> Result<Self, RunError> {
        let staging = staging_dir(dir);
        let io = |source| RunError::Write {
            path: staging.clone(),
            source,
        };
        remove_leftover(dir);
        std::fs::create_dir(&staging).map_err(io)?;
        let mut s = Self {
            dir: staging,
            lock: None,
            swapped: false,
        };
        s.lock = Some(RunLock::acquire(&s.dir)?);
        Ok(s)
    }

    /// Puts the staged run in `dir`'s place and removes the old run. The staged directory's lock
    /// moves with it, so the caller keeps holding the new run's lock.
    pub fn swap_into(mut self, dir: &Path) -> Result<RunLock, RunError> {
        let io = |source| RunError::Write {
            path: dir.to_path_buf(),
            source,
        };
        crate::durable::kill_point();
        exchange(&self.dir, dir).map_err(io)?;
        self.swapped = true;
        crate::durable::sync_parent(dir).map_err(io)?;
        crate::durable::kill_point();
        // The old run now sits at the staging path.
        let _ = std::fs::remove_dir_all(&self.dir);
        Ok(self.lock.take().expect("locked on creation"))
    }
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

/// Swaps two directories atomically (Linux `renameat2(RENAME_EXCHANGE)`); where that is not
/// supported, moves `target` aside, `staged` into its place, and the old one to `staged`'s name.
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
            return Ok(());
        }
        let e = io::Error::last_os_error();
        if !matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) {
            return Err(e);
        }
    }
    let aside = target.with_file_name(format!(
        "{}.old",
        staged.file_name().unwrap_or_default().to_string_lossy()
    ));
    std::fs::rename(target, &aside)?;
    if let Err(e) = std::fs::rename(staged, target) {
        let _ = std::fs::rename(&aside, target);
        return Err(e);
    }
    std::fs::rename(&aside, staged)
}
