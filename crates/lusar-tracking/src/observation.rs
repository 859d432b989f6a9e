//! What a stereo frame shows of a marker: each identified point's pixel in the left and / or right image.
//!
//! ## Conventions
//! Pixels are distorted image coordinates, `(0, 0)` the centre of the top-left pixel, x right, y down. Ids are the
//! marker's ids (`face.id_offset + local id`, see `lusar_models::marker`). A point seen by one camera only has the other
//! side `None`; the paper's method uses only points seen by both, the optimal method uses every observation.

use nalgebra::Point2;

use crate::error::{Result, TrackingError};
use lusar_models::ProbeMarker;

/// Which camera of the rig: `lusar_camera`'s one `Side`, re-exported here.
pub use lusar_camera::Side;

/// One identified marker point in a stereo frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointObservation {
    /// The marker's id of the point.
    pub id: u32,
    /// Its pixel in the left image, if seen there.
    pub left: Option<Point2<f64>>,
    /// Its pixel in the right image, if seen there.
    pub right: Option<Point2<f64>>,
}

impl PointObservation {
    /// The pixel on one side.
    pub fn pixel(&self, side: Side) -> Option<Point2<f64>> {
        match side {
            Side::Left => self.left,
            Side::Right => self.right,
        }
    }
}

/// The identified points of one stereo frame, sorted by id, each id once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarkerObservations {
    points: Vec<PointObservation>,
}

impl MarkerObservations {
    /// No observation.
    pub fn new() -> Self {
        Self::default()
    }

    /// Observations from a list, checked against the marker: every id must exist on it and appear once, every pixel
    /// must be finite, and every observation must have at least one side.
    pub fn from_points(marker: &ProbeMarker, mut points: Vec<PointObservation>) -> Result<Self> {
        points.sort_by_key(|p| p.id);
        for (i, p) in points.iter().enumerate() {
            if marker.point(p.id).is_none() {
                return Err(TrackingError::InvalidInput(format!(
                    "observed id {} is not a point of marker `{}`",
                    p.id, marker.name
                )));
            }
            if i > 0 && points[i - 1].id == p.id {
                return Err(TrackingError::InvalidInput(format!(
                    "id {} is observed twice",
                    p.id
                )));
            }
            if p.left.is_none() && p.right.is_none() {
                return Err(TrackingError::InvalidInput(format!(
                    "id {} has neither a left nor a right pixel",
                    p.id
                )));
            }
            for q in [p.left, p.right].into_iter().flatten() {
                if !(q.x.is_finite() && q.y.is_finite()) {
                    return Err(TrackingError::InvalidInput(format!(
                        "id {} has a non-finite pixel",
                        p.id
                    )));
                }
            }
        }
        Ok(Self { points })
    }

    /// Sets (or replaces) one side of a point.
    pub fn set(&mut self, id: u32, side: Side, pixel: Point2<f64>) {
        let i = match self.points.binary_search_by_key(&id, |p| p.id) {
            Ok(i) => i,
            Err(i) => {
                self.points.insert(
                    i,
                    PointObservation {
                        id,
                        left: None,
                        right: None,
                    },
                );
                i
            }
        };
        match side {
            Side::Left => self.points[i].left = Some(pixel),
            Side::Right => self.points[i].right = Some(pixel),
        }
    }

    /// Removes one side of a point (and the point when it has no side left).
    pub fn clear(&mut self, id: u32, side: Side) {
        if let Ok(i) = self.points.binary_search_by_key(&id, |p| p.id) {
            match side {
                Side::Left => self.points[i].left = None,
                Side::Right => self.points[i].right = None,
            }
            if self.points[i].left.is_none() && self.points[i].right.is_none() {
                self.points.remove(i);
            }
        }
    }

    /// The observations, sorted by id.
    pub fn points(&self) -> &[PointObservation] {
        &self.points
    }

    /// The observation of an id.
    pub fn get(&self, id: u32) -> Option<&PointObservation> {
        self.points
            .binary_search_by_key(&id, |p| p.id)
            .ok()
            .map(|i| &self.points[i])
    }

    /// Points seen by both cameras.
    pub fn num_stereo(&self) -> usize {
        self.points
            .iter()
            .filter(|p| p.left.is_some() && p.right.is_some())
            .count()
    }

    /// Points seen by one side.
    pub fn num_on(&self, side: Side) -> usize {
        self.points
            .iter()
            .filter(|p| p.pixel(side).is_some())
            .count()
    }

    /// Single-image observations (a stereo point counts twice).
    pub fn num_observations(&self) -> usize {
        self.num_on(Side::Left) + self.num_on(Side::Right)
    }

    /// Whether nothing was observed.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
