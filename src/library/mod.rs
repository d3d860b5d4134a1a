//! A motion library: many motions from one spec (a rear to several pitches and heights, a
//! recovery from several falls, on several robots), each an ordinary run directory, run many at
//! once on one backend and warm-started from each other ([`run`]), in shards on a cluster's
//! scheduler (Slurm arrays, Kubernetes Indexed Jobs: [`scripts`]) and merged back ([`merge`]).
//!
//! - [`spec`]: the spec file, its grids expanded into entries ([`overrides`]: how an entry's
//!   overrides change its task);
//! - [`plan`]: each entry's task, shard, goal and planned warm-start source;
//! - [`dir`]: the library directory's files;
//! - [`run`]: `library run`;
//! - [`merge`]: `library merge`;
//! - [`pick`]: the nearest solved entry to a goal;
//! - [`gallery`]: `library view`, one HTML page of every entry;
//! - [`scripts`]: `library slurm` and `library k8s`.

pub mod dir;
pub mod gallery;
pub mod merge;
pub mod neighbours;
pub mod overrides;
pub mod pick;
pub mod plan;
pub mod run;
pub mod scripts;
pub mod spec;

use std::path::PathBuf;

use crate::run::RunError;

/// Errors of a library. Each says what to fix.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    #[error("cannot read library spec {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("library spec {path}: {message}")]
    Spec { path: String, message: String },
    #[error("library entry '{entry}': {message}")]
    Entry { entry: String, message: String },
    #[error("{path} is damaged ({message}); it is not one `library run` wrote")]
    Corrupt { path: PathBuf, message: String },
    #[error(
        "{0} is not a library directory (no library.json): give `library run` an empty or new directory, or the one it wrote"
    )]
    NotALibrary(PathBuf),
    #[error(
        "{dir} holds the library of another spec ('{name}', or this one since changed): give a new --out, or run the spec it was made from"
    )]
    OtherSpec { dir: PathBuf, name: String },
    #[error("{dir} holds {holds}, not {asked}: give each shard its own --out")]
    OtherShard {
        dir: PathBuf,
        holds: String,
        asked: String,
    },
    #[error("--shard: {0}")]
    BadShard(String),
    #[error("merge: {0}")]
    Merge(String),
    #[error("pick: {0}")]
    Pick(String),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Report(Box<crate::report::ReportError>),
}

impl LibraryError {
    /// Whether the user's input is at fault (exit code 2) rather than the machine (1); a run's
    /// errors are the run's to classify.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, LibraryError::Run(_) | LibraryError::Report(_))
    }
}
