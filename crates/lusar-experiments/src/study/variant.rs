//! The ways the study's figures are computed: the paper's method, lusar's best, and the paper's method with one
//! improvement at a time (so that each improvement's gain is attributable).

use lusar_tracking::PoseMethod;
use serde::Serialize;

use crate::study::us::UsMethod;

/// How the phantom's fiducials are located.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FiducialMethod {
    /// Picked by hand (the lab's click error).
    Clicked,
    /// lusar's sub-pixel blob detection.
    Detected,
}

/// One way of computing every figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Variant {
    /// Its name in tables and files.
    pub name: &'static str,
    /// The pose estimator (calibration and reconstruction tracking alike).
    #[serde(serialize_with = "pose_method_name")]
    pub tracking: PoseMethod,
    /// How the fiducials are located.
    pub fiducials: FiducialMethod,
    /// The ultrasound calibration's solver.
    #[serde(serialize_with = "us_method_name")]
    pub us: UsMethod,
    /// The pinhead from the front surface's peak moved to the sphere's centre (else the echo's centroid).
    pub sphere_offset: bool,
}

fn pose_method_name<S: serde::Serializer>(m: &PoseMethod, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match m {
        PoseMethod::TriangulateRegister => "triangulate-register",
        PoseMethod::StereoReprojection => "stereo-reprojection",
    })
}

fn us_method_name<S: serde::Serializer>(m: &UsMethod, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match m {
        UsMethod::CorrespondingPoints => "corresponding-points",
        UsMethod::InPlane => "in-plane",
        UsMethod::Bundle { rig_prior: false } => "bundle",
        UsMethod::Bundle { rig_prior: true } => "bundle-rig-prior",
    })
}

/// The paper's method: triangulate + register, clicked fiducials, unweighted corresponding points, the pinhead
/// echo's centroid.
pub const PAPER_METHOD: Variant = Variant {
    name: "paper-method",
    tracking: PoseMethod::TriangulateRegister,
    fiducials: FiducialMethod::Clicked,
    us: UsMethod::CorrespondingPoints,
    sphere_offset: false,
};

/// lusar's best: stereo-reprojection tracking, detected fiducials, the joint bundle adjustment, the sphere's
/// front-surface offset corrected.
pub const BEST: Variant = Variant {
    name: "best",
    tracking: PoseMethod::StereoReprojection,
    fiducials: FiducialMethod::Detected,
    us: UsMethod::Bundle { rig_prior: false },
    sphere_offset: true,
};

/// Every variant the study computes: the paper's method, each improvement alone on top of it, the best, and the best
/// with the bundle adjustment's rig adjusted under its calibration prior instead of held (see `us`).
pub const VARIANTS: [Variant; 8] = [
    PAPER_METHOD,
    Variant {
        name: "+tracking",
        tracking: PoseMethod::StereoReprojection,
        ..PAPER_METHOD
    },
    Variant {
        name: "+fiducials",
        fiducials: FiducialMethod::Detected,
        ..PAPER_METHOD
    },
    Variant {
        name: "+in-plane",
        us: UsMethod::InPlane,
        ..PAPER_METHOD
    },
    Variant {
        name: "+bundle",
        us: UsMethod::Bundle { rig_prior: false },
        ..PAPER_METHOD
    },
    Variant {
        name: "+sphere-offset",
        sphere_offset: true,
        ..PAPER_METHOD
    },
    BEST,
    Variant {
        name: "best-rig-prior",
        us: UsMethod::Bundle { rig_prior: true },
        ..BEST
    },
];
