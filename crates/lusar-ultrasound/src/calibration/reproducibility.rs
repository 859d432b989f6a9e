//! Calibration reproducibility: the spread of image points mapped through calibrations from independent subsets.
//!
//! The frames are split into `k` disjoint groups of consecutive frames (the first `1/k` of the recording, the next, ...:
//! consecutive frames are nearly identical, so interleaved groups would not be independent); each group is calibrated
//! alone; the image's four corners and its centre are mapped into the probe frame by
//! each calibration. The reproducibility of a point is the mean distance of its `k` mapped positions from their centroid
//! (the paper's precision), reported per point (mm). It measures what a surgeon would see: how far an overlay moves
//! between two honest calibrations.

use lusar_geometry::stats::precision;
use nalgebra::Point2;

use super::{UsCalibration, WirePoint};
use crate::error::{Result, UltrasoundError};

/// Reproducibility of the image corners and centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Reproducibility {
    /// The image points examined (pixels): top-left, top-right, bottom-right, bottom-left, centre.
    pub image_points_px: [Point2<f64>; 5],
    /// Mean distance (mm) of each point's mapped positions from their centroid.
    pub spread_mm: [f64; 5],
    /// The calibrations of the groups.
    pub calibrations: Vec<UsCalibration>,
}

/// Calibrates `groups` disjoint subsets of the frames with `solve` and measures the spread.
pub fn reproducibility<F>(
    points: &[WirePoint],
    groups: usize,
    width_px: f64,
    height_px: f64,
    solve: F,
) -> Result<Reproducibility>
where
    F: Fn(&[WirePoint]) -> Result<UsCalibration>,
{
    if groups < 2 {
        return Err(UltrasoundError::Calibration(format!(
            "reproducibility needs at least 2 groups, got {groups}"
        )));
    }
    let mut frames: Vec<usize> = points.iter().map(|p| p.frame).collect();
    frames.sort_unstable();
    frames.dedup();
    if frames.len() < groups {
        return Err(UltrasoundError::Calibration(format!(
            "{} frames cannot form {groups} groups",
            frames.len()
        )));
    }
    let group_of = |frame: usize| -> usize {
        let rank = frames.partition_point(|f| *f < frame);
        rank * groups / frames.len()
    };
    let calibrations = (0..groups)
        .map(|g| {
            let subset: Vec<WirePoint> = points
                .iter()
                .filter(|p| group_of(p.frame) == g)
                .cloned()
                .collect();
            solve(&subset).map_err(|e| UltrasoundError::CalibrationGroup {
                group: g,
                groups,
                source: Box::new(e),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let (w, h) = (width_px - 1.0, height_px - 1.0);
    let image_points_px = [
        Point2::new(0.0, 0.0),
        Point2::new(w, 0.0),
        Point2::new(w, h),
        Point2::new(0.0, h),
        Point2::new(w / 2.0, h / 2.0),
    ];
    let mut spread_mm = [0.0; 5];
    for (s, p) in spread_mm.iter_mut().zip(&image_points_px) {
        let mapped: Vec<_> = calibrations.iter().map(|c| c.map_pixel(p)).collect();
        *s = precision(&mapped)?;
    }
    Ok(Reproducibility {
        image_points_px,
        spread_mm,
        calibrations,
    })
}
