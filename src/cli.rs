//! Command-line interface (clap).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// hyq-gpu: dynamic-motion synthesis for legged robots.
///
/// Simulates a URDF quadruped (IIT's HyQ2Max by default, embedded) with floating-base
/// articulated-body dynamics and penalty ground contact.
#[derive(Debug, Parser)]
#[command(name = "hyq-gpu", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a robot model: bodies, masses, joints with limits, collision spheres.
    Model(ModelArgs),
    /// Simulate the robot holding its nominal pose under PD and write a CSV trajectory.
    Simulate(SimulateArgs),
}

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// URDF file to load (default: the embedded HyQ2Max).
    pub urdf: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ScenarioArg {
    /// Stand in the nominal pose, feet on the ground.
    Stand,
    /// Drop from --height metres (lowest point above the ground).
    Drop,
    /// Lie on the left side (rolled 90 degrees) and settle.
    Side,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// 32-bit floats (what the GPU computes in).
    F32,
    /// 64-bit floats (the accuracy reference).
    F64,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// URDF file to load (default: the embedded HyQ2Max).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// How the simulation starts.
    #[arg(long, value_enum, default_value_t = ScenarioArg::Stand)]
    pub scenario: ScenarioArg,
    /// Drop height in m (for --scenario drop).
    #[arg(long, default_value_t = 0.3)]
    pub height: f64,
    /// Simulated time in s.
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// PD proportional gain, N m/rad.
    #[arg(long, default_value_t = 600.0)]
    pub kp: f64,
    /// PD derivative gain, N m s/rad.
    #[arg(long, default_value_t = 10.0)]
    pub kd: f64,
    /// Control step in s.
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Physics substeps per control step.
    #[arg(long, default_value_t = 1)]
    pub substeps: usize,
    /// Contact normal stiffness, N/m.
    #[arg(long, default_value_t = 1e5)]
    pub stiffness: f64,
    /// Contact normal damping, N s/m.
    #[arg(long, default_value_t = 1e3)]
    pub damping: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.9)]
    pub friction: f64,
    /// Floating-point precision of the simulation.
    #[arg(long, value_enum, default_value_t = PrecisionArg::F32)]
    pub precision: PrecisionArg,
    /// Output CSV file.
    #[arg(long, short, default_value = "trajectory.csv")]
    pub out: PathBuf,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}
