//! The calibration input: per view a name, matched board points (planar board, `z = 0`) and image points (pixels).
//!
//! # Checks
//! [`validate_views`] refuses, with a [`CameraError`] naming the view: fewer than [`MIN_VIEWS`] views; a view whose
//! board and image point lists (or point ids) differ in length; fewer than [`MIN_POINTS_PER_VIEW`] points; a NaN or
//! infinite coordinate; a board point off the plane `z = 0` by more than `BOARD_PLANE_TOLERANCE` (1e-9); repeated point ids.
//! [`check_points_inside`] refuses an image point outside the image (the image size given is not the images').
//! [`check_stereo_pairing`] refuses left and right view lists that do not pair up (counts, names, point ids).

use nalgebra::{Point2, Point3};

use crate::error::{CameraError, Result};

/// Fewest views a calibration accepts: Zhang's closed form needs three homographies for the five entries of `K`
/// (two constraints each), and the focal length is unobservable from fewer tilted views in practice.
pub const MIN_VIEWS: usize = 3;

/// Fewest points per view: a homography has 8 degrees of freedom, two per point.
pub const MIN_POINTS_PER_VIEW: usize = 4;

/// Largest `|z|` accepted for a board point (board units): the solver models a flat board at `z = 0`; this only
/// allows for the round-off of points computed from a board spec.
pub(crate) const BOARD_PLANE_TOLERANCE: f64 = 1e-9;

/// One view of a planar calibration board.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationView {
    /// A name for messages and reports (normally the image file name).
    pub name: String,
    /// The board points in board coordinates (`z = 0`, board units: mm or squares).
    pub board_points: Vec<Point3<f64>>,
    /// The matching image points (pixels, `(0, 0)` the centre of the top-left pixel).
    pub image_points: Vec<Point2<f64>>,
    /// An id per point (the board's corner id), used to pair left and right views and to name dropped corners.
    pub point_ids: Vec<u32>,
}

impl CalibrationView {
    /// A view whose point ids are `0, 1, 2, …` in list order.
    pub fn new(
        name: impl Into<String>,
        board_points: Vec<Point3<f64>>,
        image_points: Vec<Point2<f64>>,
    ) -> Self {
        let point_ids = (0..board_points.len() as u32).collect();
        CalibrationView {
            name: name.into(),
            board_points,
            image_points,
            point_ids,
        }
    }

    /// A view with explicit point ids (e.g. a partial board's corner ids).
    pub fn with_ids(
        name: impl Into<String>,
        board_points: Vec<Point3<f64>>,
        image_points: Vec<Point2<f64>>,
        point_ids: Vec<u32>,
    ) -> Self {
        CalibrationView {
            name: name.into(),
            board_points,
            image_points,
            point_ids,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.board_points.len()
    }

    /// Whether the view has no points.
    pub fn is_empty(&self) -> bool {
        self.board_points.is_empty()
    }

    /// Checks one view (see the module documentation).
    pub fn validate(&self) -> Result<()> {
        let n = self.board_points.len();
        if self.image_points.len() != n || self.point_ids.len() != n {
            return Err(CameraError::CalibrationInput(format!(
                "view {}: {} board points, {} image points and {} point ids (must be equal)",
                self.name,
                n,
                self.image_points.len(),
                self.point_ids.len()
            )));
        }
        if n < MIN_POINTS_PER_VIEW {
            return Err(CameraError::TooFewPoints {
                view: self.name.clone(),
                needed: MIN_POINTS_PER_VIEW,
                got: n,
            });
        }
        for (index, (b, q)) in self.board_points.iter().zip(&self.image_points).enumerate() {
            if !(b.x.is_finite() && b.y.is_finite() && b.z.is_finite()) {
                return Err(CameraError::NonFinitePoint {
                    view: self.name.clone(),
                    what: "board point",
                    index,
                });
            }
            if !(q.x.is_finite() && q.y.is_finite()) {
                return Err(CameraError::NonFinitePoint {
                    view: self.name.clone(),
                    what: "image point",
                    index,
                });
            }
            if b.z.abs() > BOARD_PLANE_TOLERANCE {
                return Err(CameraError::CalibrationInput(format!(
                    "view {}: board point {index} has z = {} (board points must lie on z = 0)",
                    self.name, b.z
                )));
            }
        }
        let mut ids = self.point_ids.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(CameraError::CalibrationInput(format!(
                "view {}: point id {} appears twice",
                self.name, w[0]
            )));
        }
        Ok(())
    }
}

/// Checks a list of views: at least [`MIN_VIEWS`], each valid ([`CalibrationView::validate`]).
pub fn validate_views(views: &[CalibrationView]) -> Result<()> {
    if views.len() < MIN_VIEWS {
        return Err(CameraError::TooFewViews {
            needed: MIN_VIEWS,
            got: views.len(),
        });
    }
    views.iter().try_for_each(CalibrationView::validate)
}

/// Checks that every image point lies inside a `width` x `height` image. Pixel centres are at integers, so the
/// image covers `[-0.5, width - 0.5] x [-0.5, height - 0.5]`. A point outside means the size given (a point file's
/// `image_size`, or the caller's) is not the size of the images the corners came from: the principal point and
/// the distortion's normalisation would be wrong.
pub fn check_points_inside(views: &[CalibrationView], width: u32, height: u32) -> Result<()> {
    let (w, h) = (f64::from(width), f64::from(height));
    for v in views {
        for (q, id) in v.image_points.iter().zip(&v.point_ids) {
            if !(q.x >= -0.5 && q.x <= w - 0.5 && q.y >= -0.5 && q.y <= h - 0.5) {
                return Err(CameraError::CalibrationInput(format!(
                    "view {}: point {id} at ({}, {}) px is outside the {width}x{height} image: is the image size \
                     right?",
                    v.name, q.x, q.y
                )));
            }
        }
    }
    Ok(())
}

/// Checks that left and right views pair up: the same number of views, and view by view the same name, the same
/// number of points and the same point ids in the same order (the same board corners seen by both cameras).
pub fn check_stereo_pairing(left: &[CalibrationView], right: &[CalibrationView]) -> Result<()> {
    if left.len() != right.len() {
        return Err(CameraError::CalibrationInput(format!(
            "stereo: {} left views but {} right views",
            left.len(),
            right.len()
        )));
    }
    for (i, (l, r)) in left.iter().zip(right).enumerate() {
        if l.name != r.name {
            return Err(CameraError::CalibrationInput(format!(
                "stereo: view {i} is named {:?} on the left but {:?} on the right",
                l.name, r.name
            )));
        }
        if l.len() != r.len() {
            return Err(CameraError::CalibrationInput(format!(
                "stereo: view {} has {} points on the left but {} on the right",
                l.name,
                l.len(),
                r.len()
            )));
        }
        if let Some(k) = (0..l.point_ids.len().min(r.point_ids.len()))
            .find(|&k| l.point_ids[k] != r.point_ids[k])
        {
            return Err(CameraError::CalibrationInput(format!(
                "stereo: view {}: point {k} has id {} on the left but {} on the right",
                l.name, l.point_ids[k], r.point_ids[k]
            )));
        }
    }
    Ok(())
}
