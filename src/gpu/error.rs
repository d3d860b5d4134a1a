//! Errors of the GPU backend.

/// Errors of the GPU backend.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found: install a Vulkan driver (on Debian: mesa-vulkan-drivers for the \
         software one) or use --backend cpu"
    )]
    NoAdapter,
    #[error("no hardware GPU found, only the software adapter '{name}'")]
    SoftwareOnly { name: String },
    #[error("cannot open the device '{adapter}': {message}")]
    Device { adapter: String, message: String },
    #[error("the shaders do not compile on '{adapter}': {message}")]
    Shader { adapter: String, message: String },
    #[error(
        "{population} rollouts at once (the population times its worlds per candidate) need a \
         {what} buffer of {bytes} bytes, more than '{adapter}' allows ({limit} bytes): use a \
         smaller --pop or --worlds, or --backend cpu"
    )]
    TooBig {
        adapter: String,
        population: usize,
        what: &'static str,
        bytes: u64,
        limit: u64,
    },
    #[error("the GPU backend cannot run this: {0}")]
    Unsupported(String),
    #[error("the GPU device '{adapter}' failed: {message}")]
    Lost { adapter: String, message: String },
}
