//! One writer per run directory: an advisory lock on `DIR/.lock`, held for as long as the process
//! works on the run. The operating system releases it when the process ends, however it ends, so a
//! lock left by a dead process is simply taken over.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::Path;

use crate::run::RunError;

/// The lock file's name in a run directory.
pub const LOCK_FILE: &str = ".lock";

/// A held lock on a run directory (released on drop).
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

impl RunLock {
    /// Takes the lock of `dir` (which must exist), or fails with [`RunError::Locked`] naming the
    /// process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self, RunError> {
        let path = dir.join(LOCK_FILE);
        let io = |source| RunError::Write {
            path: path.clone(),
            source,
        };
        let mut file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {
                file.set_len(0).map_err(io)?;
                file.rewind().map_err(io)?;
                writeln!(file, "{}", std::process::id()).map_err(io)?;
                Ok(Self { _file: file })
            }
            Err(TryLockError::WouldBlock) => {
                // The holder writes its pid just after it takes the lock: give it a moment.
                let mut text = String::new();
                for _ in 0..20 {
                    text.clear();
                    let _ = file.rewind().and_then(|()| file.read_to_string(&mut text));
                    if !text.trim().is_empty() {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                Err(RunError::Locked {
                    dir: dir.to_path_buf(),
                    holder: text.trim().to_string(),
                })
            }
            Err(TryLockError::Error(e)) => Err(io(e)),
        }
    }
}
