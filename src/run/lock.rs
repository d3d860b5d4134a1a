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
        let own = std::process::id().to_string();
        let mut tries = 0;
        let held = loop {
            match file.try_lock() {
                Err(TryLockError::WouldBlock) if tries < 100 && holder_of(&mut file) == own => {
                    // "Held" by this very process after it let go: a child forked by another
                    // thread shares the lock until it execs (a moment). Wait for that, briefly.
                    tries += 1;
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                other => break other,
            }
        };
        match held {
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

/// The pid the lock file names now ("" while unwritten).
fn holder_of(file: &mut File) -> String {
    let mut text = String::new();
    let _ = file.rewind().and_then(|()| file.read_to_string(&mut text));
    text.trim().to_string()
}
