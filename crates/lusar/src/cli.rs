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
    /// Detect checkerboard corners in images: every corner with its board id.
    Detect(DetectArgs),
    /// Register corresponding 3D points (absolute orientation): prints `a_from_b` and the FRE.
    Register(RegisterArgs),
    /// Triangulate corresponding pixels from a calibrated stereo rig.
    Triangulate(TriangulateArgs),
    /// Track the probe's strip marker in stereo frames (`camera_from_probe` with its covariance per frame), or
    /// register the phantom's fiducials (`lusar track phantom`).
    Track(TrackArgs),
    /// Calibrate a sensor (ultrasound: `probe_from_image` from N-wire phantom sequences).
    #[command(subcommand)]
    Calibrate(CalibrateCommand),
    /// Render the virtual lab's dataset (stereo images, ultrasound sequences, ground truth) of an apparatus.
    Simulate(SimulateArgs),
    /// Edit PLUS sequences (`merge`: per-frame poses from `lusar track` and `lusar track phantom`).
    #[command(subcommand)]
    Sequence(SequenceCommand),
    /// Reconstruct a point target (the pinhead): segment it in each ultrasound frame and map it into the camera
    /// frame through the tracked `camera_from_probe` and `probe_from_image`, each estimate with its propagated
    /// covariance; accuracy and precision against `--reference`.
    Reconstruct(ReconstructArgs),
    /// Overlay the ultrasound image on the stereo laparoscope frames: per frame, track the probe, warp the
    /// ultrasound frame into the left and right images through `camera_from_probe * probe_from_image` and the
    /// distorted camera models, draw its outline, the probe's axes and the 95 % error ring of the image centre
    /// (and of the point target with --sphere-radius); PNGs, overlay.json with the per-frame latency.
    Overlay(OverlayArgs),
    /// Run an experiment on the virtual lab (`paper`: the paper's study end to end, from rendered pixels to
    /// Tables 1-3 and the discussion's figures, with the paper's method and with lusar's best).
    #[command(subcommand)]
    Experiment(ExperimentCommand),
    /// Stream tracked ultrasound frames over OpenIGTLink (to 3D Slicer's OpenIGTLinkIF, PlusServer's names):
    /// TRANSFORM ProbeToReference and ImageToProbe, IMAGE Image, from recorded files or the virtual lab.
    Serve(ServeArgs),
}

/// Arguments of `lusar serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The tracked pose sequence `lusar track -o` wrote (with --us-calibration and --sequence).
    #[arg(long, value_name = "TRACK.json", requires_all = ["us_calibration", "sequence"], conflicts_with = "sim")]
    pub track: Option<PathBuf>,
    /// The ultrasound calibration `lusar calibrate ultrasound -o` wrote.
    #[arg(long, value_name = "CAL.json", requires = "track")]
    pub us_calibration: Option<PathBuf>,
    /// The ultrasound sequence (.mha, .mhd, .nrrd), frame i taken with tracked frame i.
    #[arg(long, value_name = "SEQ", requires = "track")]
    pub sequence: Option<PathBuf>,
    /// Stream the virtual lab instead: the paper apparatus's reconstruction sweep over the pinhead, its rendered
    /// ultrasound frames with their true poses.
    #[arg(long, required_unless_present = "track")]
    pub sim: bool,
    /// Seed of the virtual lab's poses and speckle (with --sim).
    #[arg(long, default_value_t = 1, requires = "sim")]
    pub seed: u64,
    /// Address to listen on. The default is loopback: OpenIGTLink has no authentication, so any other address lets
    /// every host that reaches it read the stream (a warning says so).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    pub listen: std::net::IpAddr,
    /// TCP port (OpenIGTLink's registered port by default; 0 lets the system choose, printed on stderr).
    #[arg(long, default_value_t = 18944)]
    pub port: u16,
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Clients served at once; one more is told the server is busy and closed.
    #[arg(long, default_value_t = 16)]
    pub max_clients: usize,
    /// Frames queued per client before its oldest is dropped (a slow client never stalls the others).
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub queue: usize,
    /// Start over at the end of the recording (until --frames or --duration, or forever).
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Stop after N frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// Stop after S seconds.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Wait for N clients to connect before the first frame.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub wait_clients: usize,
    /// OpenIGTLink header version of what is sent: 1 (protocol v1/v2 framing) or 2 (protocol v3: extended header
    /// and metadata). A client that sends version 2 gets version 2 in any case.
    #[arg(long, value_name = "V", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=2))]
    pub header_version: u16,
}

/// The experiments.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// The paper's study: rig calibrations from rendered boards, phantom registration, tracking with both rigs,
    /// per-group ultrasound calibrations, pinhead reconstruction; the tables beside the paper's.
    Paper(ExperimentArgs),
}

/// Arguments of `lusar experiment paper`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// A study TOML file (`seed`, `[errors]`, `[protocol]`, `[apparatus]`; see docs/experiments.md); without it
    /// the paper's apparatus and error model.
    #[arg(long, value_name = "STUDY.toml")]
    pub config: Option<PathBuf>,
    /// An apparatus TOML (as `lusar simulate` reads: a user's own rigs, probe, phantom) replacing the study's.
    #[arg(long, value_name = "APPARATUS.toml")]
    pub apparatus: Option<PathBuf>,
    /// Output folder for `tables.md`, `results.json` and `study.toml` (created).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Seed of every random draw (overrides the file's): the same seed gives the same tables.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Repeat the whole study N times (seeds SEED, SEED+1, ...), everything shared re-drawn, in parallel: each
    /// cell's distribution over trials and the paired difference of lusar's best and the paper's method.
    #[arg(long, value_name = "N")]
    pub trials: Option<usize>,
    /// With `--trials`: the error budget, the trials re-run with each error source off in turn and with none.
    #[arg(long, requires = "trials")]
    pub budget: bool,
    /// Print the tables as JSON on stdout instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Replace existing files in `--out`.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `lusar overlay`.
#[derive(Debug, Args)]
pub struct OverlayArgs {
    /// The stereo rig (`lusar calibrate stereo -o`, a lusar-rig JSON or OpenCV YAML).
    #[arg(long, value_name = "RIG")]
    pub rig: PathBuf,
    /// The probe's marker model (TOML).
    #[arg(long, value_name = "probe.toml")]
    pub marker: PathBuf,
    /// The ultrasound calibration (`lusar calibrate ultrasound -o`).
    #[arg(long, value_name = "CAL.json")]
    pub us_calibration: PathBuf,
    /// Left images, in frame order.
    #[arg(long, num_args = 1.., required = true, value_name = "PNG")]
    pub left: Vec<PathBuf>,
    /// Right images, paired with --left.
    #[arg(long, num_args = 1.., required = true, value_name = "PNG")]
    pub right: Vec<PathBuf>,
    /// The ultrasound sequence (.mha, .mhd, .nrrd): frame i goes with stereo pair i.
    #[arg(long, value_name = "SEQ")]
    pub ultrasound: PathBuf,
    /// Output folder: left_NNNN.png, right_NNNN.png and overlay.json (created; files in it kept unless --force).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also find the point target (a sphere of this radius, mm: the pinhead) in each ultrasound frame and draw it
    /// with its own 95 % ring.
    #[arg(long, value_name = "MM")]
    pub sphere_radius: Option<f64>,
    /// Standard deviation (mm) of the point target's distance from the image plane, in its ring.
    #[arg(long, default_value_t = 0.0, value_name = "MM")]
    pub elevation_sd: f64,
    /// Blend weight of the ultrasound image, in (0, 1].
    #[arg(long, default_value_t = 0.6)]
    pub alpha: f64,
    /// Overwrite existing files.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `lusar reconstruct`.
#[derive(Debug, Args)]
pub struct ReconstructArgs {
    /// The ultrasound sequence (.mha, .mhd, .nrrd; 8-bit B-mode), frame i taken with stereo frame i.
    #[arg(long, value_name = "SEQ")]
    pub sequence: PathBuf,
    /// The tracked pose sequence `lusar track -o` wrote (one frame per ultrasound frame).
    #[arg(long, value_name = "TRACK.json")]
    pub track: PathBuf,
    /// The ultrasound calibration `lusar calibrate ultrasound -o` wrote.
    #[arg(long, value_name = "CAL.json")]
    pub us_calibration: PathBuf,
    /// Radius (mm) of a spherical target: the echo comes from its front surface, so the centre is this much deeper
    /// along the beam (the paper's pinhead: 1.25). Off when not given.
    #[arg(long, value_name = "MM")]
    pub sphere_radius: Option<f64>,
    /// Standard deviation (mm) of the target's distance from the image plane, entered into each estimate's
    /// covariance (the elevation slab; one frame cannot observe it).
    #[arg(long, value_name = "MM", default_value_t = 0.0)]
    pub elevation_sd: f64,
    /// A reference position of the target in the camera frame, `X,Y,Z` (mm): reports accuracy against it.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub reference: Option<String>,
    /// Outputs.
    #[command(flatten)]
    pub out: OutputArgs,
}

/// What to do with a PLUS sequence.
#[derive(Debug, Subcommand)]
pub enum SequenceCommand {
    /// Write a copy of a PLUS sequence whose probe and reference transforms come from lusar's tracking: per frame
    /// ProbeToTracker = camera_from_probe (OK), or identity with status INVALID where the probe was not tracked;
    /// ReferenceToTracker = camera_from_phantom. The tracker is the rig's left camera; calibrate the result with a
    /// device set whose PhantomToReference is the identity.
    Merge(MergeArgs),
}

/// Arguments of `lusar sequence merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The ultrasound sequence (.mha, .mhd, .nrrd), frame i taken with stereo frame i.
    #[arg(long, value_name = "SEQ")]
    pub sequence: PathBuf,
    /// The tracked pose sequence `lusar track -o` wrote (one frame per ultrasound frame).
    #[arg(long, value_name = "TRACK.json")]
    pub track: PathBuf,
    /// The phantom registration `lusar track phantom -o` wrote.
    #[arg(long, value_name = "PHANTOM.json")]
    pub phantom: PathBuf,
    /// The merged sequence (.mha or .nrrd; written atomically, never overwritten without --force).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
    /// Name of the probe's transform (PLUS name).
    #[arg(long, default_value = "ProbeToTracker", value_name = "NAME")]
    pub probe_transform: String,
    /// Name of the phantom's reference transform (PLUS name).
    #[arg(long, default_value = "ReferenceToTracker", value_name = "NAME")]
    pub reference_transform: String,
}

/// Dataset parts `lusar simulate --only` selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimKind {
    /// Board views for stereo calibration.
    Board,
    /// N-wire ultrasound calibration sweeps.
    Calibration,
    /// Pinhead reconstruction sweeps.
    Reconstruction,
    /// The focus study.
    Focus,
}

/// Arguments of `lusar simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The apparatus: `paper` (the paper's preset), `hd` (an HD 1920x1080 stereo laparoscope close to the board:
    /// its board views only) or an apparatus TOML file (missing fields keep the paper preset's).
    #[arg(value_name = "APPARATUS")]
    pub apparatus: String,
    /// Output folder (created; see docs/virtual-lab.md for the layout).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed of every random draw: the same seed gives the same bytes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Replace existing files.
    #[arg(long)]
    pub force: bool,
    /// Only these parts (repeatable).
    #[arg(long, value_enum, value_name = "KIND")]
    pub only: Vec<SimKind>,
    /// At most this many frames per part (a quick subset; the poses are the full run's).
    #[arg(long, value_name = "N")]
    pub max_frames: Option<usize>,
}

/// What to calibrate.
#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// Camera calibration from checkerboard images (or a point file): intrinsics with their standard deviations,
    /// per-view and per-corner residuals, outliers dropped and reported.
    Camera(CameraCalibrationArgs),
    /// Stereo calibration: both cameras' intrinsics and right_from_left refined jointly, with standard deviations.
    Stereo(StereoCalibrationArgs),
    /// N-wire ultrasound calibration from PLUS files: segments the wire echoes, solves `probe_from_image` with its
    /// uncertainty, and reports PLUS's 3D reprojection error on the calibration and validation sequences.
    ///
    /// Frames are brought to MF on read as their UltrasoundImageOrientation says (UF: columns reversed,
    /// x' = (W-1) - x; MN: rows reversed; UN: both; a third letter A/D/N changes nothing for 2-D frames), with a
    /// note on stderr; ImageToProbe is then for the MF frames, as PLUS's. A header that contradicts the echoes
    /// (mirrored frames labelled MF) fails the job, see --no-handedness-check. RGB / RGBA MetaImage frames are read
    /// as brightness, BT.601 luma Y = 0.299 R + 0.587 G + 0.114 B.
    Ultrasound(UltrasoundArgs),
}

/// Pixel-spacing model of the ultrasound calibration.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ScaleArg {
    /// Separate x and y spacings (as PLUS).
    Anisotropic,
    /// One spacing for x and y.
    Isotropic,
    /// Spacing given by --spacing and held fixed (the paper's rigid calibration).
    Known,
}

/// Objective of the ultrasound calibration's refinement.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ObjectiveArg {
    /// 3D error of the middle-wire points (mm), the figure PLUS reports.
    Pre3d,
    /// In-plane error of all three echoes of every N (pixels).
    InPlane,
    /// No refinement: PLUS's linear least-squares solution, with its covariance.
    Linear,
}

/// Arguments of `lusar calibrate ultrasound`.
#[derive(Debug, Args)]
pub struct UltrasoundArgs {
    /// PLUS device-set XML with the PhantomDefinition, the Segmentation parameters and PhantomToReference.
    #[arg(long, value_name = "CONFIG.xml")]
    pub plus_config: PathBuf,
    /// Phantom geometry as the project's TOML, replacing the device set's PhantomDefinition.
    #[arg(long, value_name = "PHANTOM.toml")]
    pub phantom: Option<PathBuf>,
    /// Tracked calibration sequence (.mha, .mhd, .nrrd) with ProbeToTracker and ReferenceToTracker per frame.
    #[arg(long, value_name = "SEQ")]
    pub calibration: PathBuf,
    /// Tracked validation sequence, recorded separately: its error is the honest one.
    #[arg(long, value_name = "SEQ")]
    pub validation: Option<PathBuf>,
    /// Pixel-spacing model.
    #[arg(long, value_enum, default_value = "anisotropic")]
    pub scale: ScaleArg,
    /// What the refinement minimises: the middle-wire 3D error (PLUS's PRE3D) or the in-plane error of every echo.
    #[arg(long, value_enum, default_value = "pre3d")]
    pub objective: ObjectiveArg,
    /// Known spacing "SX,SY" in mm/pixel (with --scale known; also the start of the other models if given).
    #[arg(long, value_name = "SX,SY")]
    pub spacing: Option<String>,
    /// k of the k-sigma outlier rejection on the 3D error; 0 turns it off.
    #[arg(long, default_value_t = 3.0, value_name = "K")]
    pub reject_k: f64,
    /// Write the result as PLUS's ImageToProbe transform in a PlusConfiguration XML (default with -o: beside it,
    /// as <stem>.plus.xml).
    #[arg(long, value_name = "FILE")]
    pub plus_xml: Option<PathBuf>,
    /// Write a diagnostic PNG (candidates, lines, labelled echoes) of every frame whose segmentation failed into DIR.
    #[arg(long, value_name = "DIR")]
    pub diagnostics: Option<PathBuf>,
    /// Skip the handedness check. By default the frames are also calibrated mirrored left-right, and the job
    /// fails (exit 1, nothing written) when the mirrored reading fits three times better: the header's
    /// UltrasoundImageOrientation is then wrong (a UF recording labelled MF).
    #[arg(long)]
    pub no_handedness_check: bool,
    /// Use the device set's Segmentation values as they are (as PLUS does). By default they are hints: the
    /// spacing, the morphology sizes and the pattern tolerances are tuned on a sample of the calibration frames
    /// and the changed values reported.
    #[arg(long)]
    pub no_tune: bool,
    /// Write the result even when a quality gate says it is probably wrong (too few frames used, many outliers,
    /// validation error far above the calibration error, a calibrated spacing far from the segmentation's).
    #[arg(long)]
    pub accept: bool,
    /// Frame transform of the probe marker (PLUS name).
    #[arg(long, default_value = "ProbeToTracker", value_name = "NAME")]
    pub probe_transform: String,
    /// Frame transform of the phantom's reference marker (PLUS name).
    #[arg(long, default_value = "ReferenceToTracker", value_name = "NAME")]
    pub reference_transform: String,
    /// Output options.
    #[command(flatten)]
    pub out: OutputArgs,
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

/// Arguments of `lusar detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Inner-corner counts COLSxROWS (OpenCV's patternSize, e.g. 9x6).
    #[arg(long, value_name = "COLSxROWS")]
    pub board: String,
    /// Images (PNG, JPEG; colour is converted to grey).
    #[arg(required = true, value_name = "IMAGES")]
    pub images: Vec<PathBuf>,
    /// Print one JSON object per image on stdout: {"file", "found", "corners": [[x, y], ...], "ids": [...]}.
    #[arg(long)]
    pub json: bool,
    /// Write each image with its detections drawn into DIR (as <name>.detected.png).
    #[arg(long, value_name = "DIR")]
    pub draw: Option<PathBuf>,
    /// A pixel's height over its width: 2 for one field of an interlaced frame (1920x540 stored for 1920x1080),
    /// detected with square pixels and reported in the field's own pixels. Default: 2 for images at least 2.5 times
    /// as wide as high (said so), else 1.
    #[arg(long, value_name = "H/W")]
    pub pixel_aspect: Option<f64>,

    /// Overwrite drawn images that exist.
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
    /// Stereo rig: the project's JSON (.json) or OpenCV FileStorage YAML (camera matrices, distortion, R and T of
    /// right_from_left).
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

/// Board, solver and report options shared by `calibrate camera` and `calibrate stereo`.
#[derive(Debug, Args)]
pub struct BoardCalibrationArgs {
    /// Inner-corner counts COLSxROWS (OpenCV's patternSize, e.g. 9x6). Needed with images.
    #[arg(long, value_name = "COLSxROWS")]
    pub board: Option<String>,
    /// A pixel's height over its width: 2 for one field of an interlaced frame (1920x540 stored for 1920x1080),
    /// detected with square pixels and reported in the field's own pixels. Default: 2 for images at least 2.5 times
    /// as wide as high (said so), else 1.
    #[arg(long, value_name = "H/W")]
    pub pixel_aspect: Option<f64>,

    /// Side of one square (mm, or any unit: the extrinsics come out in it).
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub square: f64,
    /// Estimate the skew (K[0][1]); by default it is held at 0, as OpenCV and the Caltech toolbox do.
    #[arg(long)]
    pub free_skew: bool,
    /// Hold k3 at 0.
    #[arg(long)]
    pub fix_k3: bool,
    /// Hold p1 and p2 at 0.
    #[arg(long)]
    pub fix_tangential: bool,
    /// Hold fx/fy at its initial value.
    #[arg(long)]
    pub fix_aspect_ratio: bool,
    /// Hold the principal point at the image centre.
    #[arg(long)]
    pub fix_principal_point: bool,
    /// k of the k-sigma outlier rule on corners and views; 0 turns it off.
    #[arg(long, value_name = "K", default_value_t = 5.0)]
    pub reject_k: f64,
    /// Write PNG charts (residuals, per-view RMS, coverage, projection uncertainty) into DIR.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Distance along the rays (board units) at which the report's projection uncertainty is mapped; default: the
    /// median distance of the boards.
    #[arg(long, value_name = "D")]
    pub uncertainty_distance: Option<f64>,
    /// Also write ROS camera_info YAML (PREFIX.yaml; for a rig PREFIX_left.yaml and PREFIX_right.yaml).
    #[arg(long, value_name = "PREFIX")]
    pub ros: Option<PathBuf>,
    /// Output options: -o FILE writes the calibration, as the project's JSON (.json) or OpenCV FileStorage YAML
    /// (.yml, .yaml), chosen by the extension.
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Arguments of `lusar calibrate camera`.
#[derive(Debug, Args)]
pub struct CameraCalibrationArgs {
    /// Board images (PNG, JPEG), one view each.
    #[arg(
        value_name = "IMAGES",
        required_unless_present = "points",
        conflicts_with = "points"
    )]
    pub images: Vec<PathBuf>,
    /// Corners found elsewhere: a point file (.json or .csv, docs/formats.md), or a folder of OpenCV-style `x y` text
    /// files (one view per file, with --board and --square), instead of images.
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// Image size WxH (with --points when the file does not give it).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<String>,
    /// Board, solver, report and output options.
    #[command(flatten)]
    pub common: BoardCalibrationArgs,
}

/// Arguments of `lusar calibrate stereo`.
#[derive(Debug, Args)]
pub struct StereoCalibrationArgs {
    /// Left images, one per view.
    #[arg(long, value_name = "IMAGES", num_args = 1.., required_unless_present = "left_points")]
    pub left: Vec<PathBuf>,
    /// Right images, paired with --left in order.
    #[arg(long, value_name = "IMAGES", num_args = 1.., required_unless_present = "right_points")]
    pub right: Vec<PathBuf>,
    /// Left corners from a point file, or a folder of OpenCV-style `x y` files (with --board and --square), instead
    /// of images. Views pair with --right-points by name: names that differ only by `left`/`right` (`left-1095`,
    /// `right-1095`) are one stereo view; views without a partner are left out, with a note.
    #[arg(
        long,
        value_name = "FILE",
        requires = "right_points",
        conflicts_with = "left"
    )]
    pub left_points: Option<PathBuf>,
    /// Right corners from a point file or a folder of OpenCV-style `x y` files.
    #[arg(
        long,
        value_name = "FILE",
        requires = "left_points",
        conflicts_with = "right"
    )]
    pub right_points: Option<PathBuf>,
    /// Image size WxH (with point files that do not give it).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<String>,
    /// Hold both cameras' intrinsics at their mono calibrations (OpenCV's CALIB_FIX_INTRINSIC).
    #[arg(long)]
    pub fix_intrinsics: bool,
    /// Do not compute and store the rectification (R1 R2 P1 P2 Q).
    #[arg(long)]
    pub no_rectify: bool,
    /// How much of the images the rectification keeps: OpenCV's stereoRectify alpha in [0, 1] (0: only rectified
    /// pixels with a valid source, 1: every valid source pixel).
    ///
    /// 0 zooms in until every rectified pixel of both images has a valid source pixel (some source pixels are
    /// cropped); 1 zooms out until every valid source pixel of both is kept (some rectified pixels are black); values
    /// between interpolate the focal length. Pixels beyond a camera's distortion fold (where the fitted distortion
    /// stops increasing with the radius, as at a wide-angle scope's corners) are never valid: they are left out, not
    /// an error. See docs/conventions.md, "Rectification".
    #[arg(
        long,
        value_name = "A",
        default_value_t = 0.0,
        conflicts_with = "no_rectify"
    )]
    pub alpha: f64,
    /// Board, solver, report and output options.
    #[command(flatten)]
    pub common: BoardCalibrationArgs,
}

/// Pose estimator of `lusar track`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TrackMethodArg {
    /// The paper's: triangulate the corners seen by both cameras, register the marker model to them.
    Paper,
    /// Minimise the reprojection error of the model in both images at once (stereo pose bundle adjustment).
    Optimal,
}

/// Motion model of `lusar track` over frames.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PredictionArg {
    /// Search every frame in the whole image.
    None,
    /// Search first around the last pose.
    ConstantPosition,
    /// Search first around the last pose moved by the last motion.
    ConstantVelocity,
}

/// Arguments of `lusar track`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct TrackArgs {
    /// Register the phantom instead of tracking the probe.
    #[command(subcommand)]
    pub phantom: Option<TrackCommand>,
    /// Stereo rig: the project's JSON (.json) or OpenCV FileStorage YAML (camera matrices, distortion, R and T of
    /// right_from_left).
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "calibrations",
        conflicts_with = "calibrations"
    )]
    pub rig: Option<PathBuf>,
    /// A calibration library instead of one rig: a folder with `library.toml` naming each focus setting's rig file
    /// (docs/formats.md). Each frame scores every setting from the marker, the best is chosen with hysteresis and
    /// tracked with, and the frame records the choice, its score and a stale flag (`focus` in the output).
    #[arg(long, value_name = "DIR")]
    pub calibrations: Option<PathBuf>,
    /// With --calibrations: the per-frame false-alarm rate of the stale test.
    #[arg(long, value_name = "ALPHA", default_value_t = lusar_tracking::focus_score::DEFAULT_FALSE_ALARM_RATE, requires = "calibrations")]
    pub stale_alpha: f64,
    /// Probe marker model (TOML, kind = "probe-marker").
    #[arg(long, value_name = "FILE", required = true)]
    pub marker: Option<PathBuf>,
    /// Left images (PNG, JPEG), one per frame, in time order.
    #[arg(long, value_name = "IMAGES", num_args = 1.., required = true)]
    pub left: Vec<PathBuf>,
    /// Right images, paired with --left in order.
    #[arg(long, value_name = "IMAGES", num_args = 1.., required = true)]
    pub right: Vec<PathBuf>,
    /// Pose estimator.
    #[arg(long, value_enum, default_value = "optimal")]
    pub method: TrackMethodArg,
    /// Corner noise (px per axis) the covariances are scaled by.
    #[arg(long, default_value_t = 0.1, value_name = "PX")]
    pub sigma: f64,
    /// Estimate the corner noise from each frame's residuals instead of using --sigma.
    #[arg(long)]
    pub estimate_sigma: bool,
    /// Optimal method: Huber loss with threshold K * sigma.
    #[arg(long, value_name = "K")]
    pub huber: Option<f64>,
    /// A pixel's height over its width in the images and the rig (2 for fields of interlaced frames, the rig
    /// calibrated on fields): the marker is searched with square pixels, its points kept in the images' own pixels.
    /// Default: 2 when the rig's images are at least 2.5 times as wide as high (said so), else 1.
    #[arg(long, value_name = "H/W")]
    pub pixel_aspect: Option<f64>,
    /// Paper's method: weight the registration by the triangulation covariances.
    #[arg(long)]
    pub weighted: bool,
    /// Motion model used to search each frame near the predicted marker first.
    #[arg(long, value_enum, default_value = "constant-velocity")]
    pub prediction: PredictionArg,
    /// Output options: -o FILE writes the tracked pose sequence (docs/formats.md, `lusar-tracked-sequence`).
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Subcommands of `lusar track`.
#[derive(Debug, Subcommand)]
pub enum TrackCommand {
    /// Register the phantom's fiducials: `camera_from_phantom`, its FRE and covariance.
    Phantom(PhantomArgs),
}

/// Arguments of `lusar track phantom`.
#[derive(Debug, Args)]
pub struct PhantomArgs {
    /// Stereo rig: the project's JSON (.json) or OpenCV FileStorage YAML.
    #[arg(long, value_name = "FILE")]
    pub rig: PathBuf,
    /// Phantom fiducial model (TOML, kind = "phantom-fiducials").
    #[arg(long, value_name = "FILE")]
    pub fiducials: PathBuf,
    /// Picked fiducial centres: CSV "name,left_u,left_v,right_u,right_v" or JSON (by extension .json).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["left", "right"], required_unless_present_all = ["left", "right"])]
    pub picked: Option<PathBuf>,
    /// Left image: fiducials detected as bright round blobs.
    #[arg(long, value_name = "IMG", requires = "right")]
    pub left: Option<PathBuf>,
    /// Right image.
    #[arg(long, value_name = "IMG", requires = "left")]
    pub right: Option<PathBuf>,
    /// Fiducial-centre noise (px per axis) the covariance is scaled by.
    #[arg(long, default_value_t = 0.3, value_name = "PX")]
    pub sigma: f64,
    /// Output options.
    #[command(flatten)]
    pub out: OutputArgs,
}
