//! The command-line grammar (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// lusar: tracked laparoscopic ultrasound and augmented reality.
///
/// Exit codes: 0 done, 1 the job failed, 2 bad usage or bad input.
#[derive(Debug, Parser)]
#[command(name = "lusar", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// The job to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The jobs.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Register corresponding 3D points (absolute orientation): prints `a_from_b` and the FRE.
    Register(RegisterArgs),
    /// Triangulate corresponding pixels from a calibrated stereo rig.
    Triangulate(TriangulateArgs),
}

/// Output options shared by the jobs.
#[derive(Debug, Args)]
pub struct OutputArgs {
    /// Print a JSON summary on stdout instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the full result as JSON to this file (written atomically; never overwritten without --force).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `lusar register`.
#[derive(Debug, Args)]
pub struct RegisterArgs {
    /// Points in frame b (the model), one "x y z" or "x,y,z" per line; '#' starts a comment.
    #[arg(long, value_name = "FILE")]
    pub from: PathBuf,
    /// The same points, in the same order, measured in frame a.
    #[arg(long, value_name = "FILE")]
    pub to: PathBuf,
    /// Per-point weights (one number per line), e.g. inverse variances.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Also fit an isotropic scale (similarity transform).
    #[arg(long)]
    pub similarity: bool,
    /// Output options.
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Triangulation method.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// DLT on undistorted normalised coordinates.
    Linear,
    /// Closest point to the back-projected rays.
    Midpoint,
    /// Reprojection-error minimisation (maximum likelihood).
    Refined,
}

/// Arguments of `lusar triangulate`.
#[derive(Debug, Args)]
pub struct TriangulateArgs {
    /// Stereo rig as OpenCV FileStorage YAML (camera matrices, distortion, R and T of right_from_left).
    #[arg(long, value_name = "FILE")]
    pub rig: PathBuf,
    /// Pixel files of the left camera, one per frame, one "x y" per line.
    #[arg(long, value_name = "FILE", num_args = 1.., required = true)]
    pub left: Vec<PathBuf>,
    /// Pixel files of the right camera, paired with --left in order.
    #[arg(long, value_name = "FILE", num_args = 1.., required = true)]
    pub right: Vec<PathBuf>,
    /// Triangulation method.
    #[arg(long, value_enum, default_value = "refined")]
    pub method: MethodArg,
    /// Per-axis pixel noise (px) for the reported covariances.
    #[arg(long, default_value_t = 0.2, value_name = "PX")]
    pub sigma: f64,
    /// Checkerboard inner-corner counts COLSxROWS: also report the spacing of neighbouring corners.
    #[arg(long, value_name = "COLSxROWS")]
    pub board: Option<String>,
    /// Output options.
    #[command(flatten)]
    pub out: OutputArgs,
}
