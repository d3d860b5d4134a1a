//! The one integration-test binary (keeps link time down); each module is one area.

mod common;

mod cli;
mod cmaes;
mod confirmation;
mod conservation;
mod contact;
mod cross_check;
mod flight;
mod full_disk;
mod goal_margin;
mod gpu;
mod gpu_spatial;
mod handover;
mod house;
mod kill_points;
mod lanes;
mod library;
mod meshes;
mod model_file;
mod optimize;
mod pinocchio;
mod readers;
mod robots;
mod robust;
mod run_dir;
mod safe_files;
mod sampling;
mod slurm;
mod stages;
mod stance;
mod task_sim;
mod together;
mod urdf_errors;
