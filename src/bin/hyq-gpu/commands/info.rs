//! `hyq-gpu info`: the GPU adapters wgpu sees, and what `--backend auto` would take.

use anyhow::Result;

use hyq_gpu::backend::Backend;
use hyq_gpu::gpu::{AdapterChoice, GpuBackend, list_adapters};

pub fn run() -> Result<()> {
    let adapters = list_adapters();
    if adapters.is_empty() {
        println!(
            "no GPU adapters: the GPU backend is unavailable (on Debian, `apt install mesa-vulkan-drivers` gives the lavapipe software driver); the CPU backend has {} threads",
            rayon::current_num_threads()
        );
        return Ok(());
    }
    println!("{} adapter(s):", adapters.len());
    for (i, a) in adapters.iter().enumerate() {
        println!("[{i}] {}", a.name);
        println!(
            "    backend {}, type {}, driver {}",
            a.backend, a.device_type, a.driver
        );
        println!(
            "    max storage buffer binding {} MiB, max buffer {} MiB, {} storage buffers per stage, {} invocations per workgroup, {} workgroups per dimension",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_storage_buffers_per_shader_stage,
            a.max_compute_invocations_per_workgroup,
            a.max_compute_workgroups_per_dimension
        );
    }
    match GpuBackend::new(AdapterChoice::Hardware) {
        Ok(g) => println!("--backend auto takes: {}", g.name()),
        Err(e) => println!("--backend auto takes the CPU backend ({e})"),
    }
    Ok(())
}
