//! Finding the marker's faces in a stereo pair: one `lusar_vision::strip` search per face and image, optionally in
//! a predicted region of interest first.
//!
//! ## Method
//! - Faces are searched longest first. `detect_strip` takes the longest run of saddles in the image, so with the
//!   7x2 in view a 6x2 search would find the 7x2's row and give nothing: each found face is therefore painted out
//!   (its board plus half a square, filled with the grey of its surroundings) before the next face is searched.
//!   A face missed is searched once more after another face has been painted out (the other face's row may
//!   have been the longest in the image).
//! - Ids: `face.id_offset + strip id` (the strip's ids are the face's local ids, `lusar_models::marker`).
//! - With a predicted pose, each face is first searched in the bounding box of its predicted vertices in that image,
//!   grown by [`DetectConfig::roi_margin_squares`] squares. A detection there is accepted only if every one of its
//!   points is nearer the predicted pixel of its own id than to that of any other marker point: the ids still come
//!   from the detector's own identification, the prediction can only veto them. A veto or a miss falls back to
//!   the whole image, so a wrong prediction costs time, never an id.
//!
//! - A 180°-symmetric face (the 6x2: `squares_long + squares_short` even) is identified by `lusar_vision::strip`
//!   only up to a half turn; `crate::symmetry` decides its orientation from the rest of the marker.
//!
//! ## Limits (from `lusar_vision::strip`)
//! A partial view of one strip's end can be taken for the other strip when that one is not in view; the ROI check
//! catches it when a prediction exists, the full-image search cannot.

use lusar_camera::{CameraModel, StereoRig};
use lusar_models::marker::{FaceColour, MarkerFace, ProbeMarker};
use lusar_vision::{
    DetectorConfig, GreyImage, SquareColour, StripDetection, StripSpec, detect_strip,
};
use nalgebra::{Isometry3, Point2, Vector3};

use crate::error::{Result, TrackingError};
use crate::observation::{MarkerObservations, Side};
use crate::pixel_aspect;
use crate::planar_pose::homography;
use crate::symmetry::{self, half_turn, is_symmetric};

/// Smallest ROI side (px): `lusar_vision::strip` searches images under 64 px at full resolution only, which misses
/// larger squares' corners; a little more leaves room for its borders.
pub(crate) const MIN_ROI_SIDE_PX: f64 = 80.0;
/// Default ROI margin (squares) around a face's predicted vertices: room for the strip's tape end (which the
/// detector needs to see) and for a prediction off by about a square.
pub const DEFAULT_ROI_MARGIN_SQUARES: f64 = 1.5;
/// Margin (squares) painted out around a found face: covers its border vertices' surroundings, short of the other
/// face's board on the paper probe (whose boards are ~1.4 squares apart at their nearest).
pub(crate) const MASK_MARGIN_SQUARES: f64 = 0.5;

/// Options of the marker search.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// The strip detector's options. Default `DetectorConfig::default()` (lusar-vision's defaults).
    pub detector: DetectorConfig,
    /// ROI margin around a predicted face (squares). Default [`DEFAULT_ROI_MARGIN_SQUARES`].
    pub roi_margin_squares: f64,
    /// A pixel's height over its width in the images (2 for one field of an interlaced frame; the rig calibrated
    /// in the same pixels): each image is stretched to square pixels for the search and the points come back in
    /// the image's own pixels (`crate::pixel_aspect`). Default 1.
    pub pixel_aspect: f64,
}

impl Default for DetectConfig {
    fn default() -> Self {
        DetectConfig {
            detector: DetectorConfig::default(),
            roi_margin_squares: DEFAULT_ROI_MARGIN_SQUARES,
            pixel_aspect: 1.0,
        }
    }
}

/// How a frame was searched.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SearchReport {
    /// Face searches done in a predicted ROI (per face and image).
    pub roi_searches: usize,
    /// ROI searches whose detection was accepted.
    pub roi_hits: usize,
    /// ROI detections vetoed because their ids disagreed with the prediction.
    pub roi_vetoes: usize,
    /// Face searches done in the whole image (first choice or fallback).
    pub full_searches: usize,
    /// Detections of 180°-symmetric faces whose orientation could not be decided and were dropped.
    pub symmetric_dropped: usize,
}

/// A rectangle of pixels `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Roi {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

/// The strip specification of a face (`lusar_vision::strip` detects 2-square-wide strips only).
pub fn strip_spec(face: &MarkerFace) -> Result<StripSpec> {
    let spec = StripSpec {
        squares_long: face.squares_long,
        squares_short: face.squares_short,
        square_mm: face.square_mm,
        first_square: match face.first_square {
            FaceColour::Dark => SquareColour::Dark,
            FaceColour::Light => SquareColour::Bright,
        },
    };
    spec.validate().map_err(|source| TrackingError::FaceStrip {
        face: face.name.clone(),
        source,
    })?;
    Ok(spec)
}

/// Checks that both images have their camera's size.
pub(crate) fn check_image_sizes(
    rig: &StereoRig,
    left: &GreyImage,
    right: &GreyImage,
) -> Result<()> {
    for (view, img, cam) in [("left", left, &rig.left), ("right", right, &rig.right)] {
        if img.width() != cam.width() || img.height() != cam.height() {
            return Err(TrackingError::ImageSize {
                view,
                width: img.width(),
                height: img.height(),
                expected_width: cam.width(),
                expected_height: cam.height(),
            });
        }
    }
    Ok(())
}

/// The sub-image of `roi` (clamped to the image); `None` if empty.
pub fn crop(img: &GreyImage, roi: &Roi) -> Option<GreyImage> {
    let (x1, y1) = (roi.x1.min(img.width()), roi.y1.min(img.height()));
    if roi.x0 >= x1 || roi.y0 >= y1 {
        return None;
    }
    let w = img.width() as usize;
    let mut data = Vec::with_capacity(((x1 - roi.x0) * (y1 - roi.y0)) as usize);
    for y in roi.y0..y1 {
        let row = y as usize * w;
        data.extend_from_slice(&img.data()[row + roi.x0 as usize..row + x1 as usize]);
    }
    GreyImage::from_raw(x1 - roi.x0, y1 - roi.y0, data).ok()
}

/// Face order of the search: longest first (see the module documentation).
fn search_order(marker: &ProbeMarker) -> Vec<usize> {
    let mut order: Vec<usize> = (0..marker.faces.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(marker.faces[i].squares_long));
    order
}

/// Predicted pixels of every marker point (id, pixel) in one camera; points that cannot be projected are left out.
fn predicted_pixels(
    camera: &CameraModel,
    camera_from_probe: &Isometry3<f64>,
    marker: &ProbeMarker,
) -> Vec<(u32, Point2<f64>)> {
    marker
        .points()
        .iter()
        .filter_map(|p| {
            camera
                .project(&(camera_from_probe * p.position))
                .ok()
                .map(|q| (p.id, q))
        })
        .collect()
}

/// Whether every detected point is nearer the prediction of its own id than of any other id.
fn agrees(points: &[(u32, Point2<f64>)], predicted: &[(u32, Point2<f64>)]) -> bool {
    points.iter().all(|(id, q)| {
        predicted
            .iter()
            .min_by(|a, b| {
                (a.1 - q)
                    .norm_squared()
                    .total_cmp(&(b.1 - q).norm_squared())
            })
            .is_some_and(|(nearest, _)| nearest == id)
    })
}

/// A found face's paint-out (see the module documentation): a convex quadrilateral (full-image pixels) and the
/// grey it is filled with. Masks are kept as shapes and painted into whichever image is searched next (a crop or
/// a copy of the whole image), so the whole image is never copied for the ROI searches.
#[derive(Clone, Debug)]
struct Mask {
    corners: [Point2<f64>; 4],
    /// The sign of the quadrilateral's orientation (inside: every edge's cross product has this sign or is 0).
    sign: f64,
    fill: u8,
    /// Inclusive bounding box of the pixels to test, clamped to the image: `[x0, x1, y0, y1]`.
    bounds: [i64; 4],
}

impl Mask {
    /// Whether pixel `(x, y)` (full-image pixels) is painted.
    #[inline]
    fn contains(&self, x: f64, y: f64) -> bool {
        let c = &self.corners;
        (0..4).all(|k| {
            let (a, b) = (c[k], c[(k + 1) % 4]);
            self.sign * ((b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x)) >= 0.0
        })
    }

    /// Paints the mask into `img`, whose pixel `(0, 0)` is pixel `(dx, dy)` of the full image.
    fn apply(&self, img: &mut GreyImage, dx: u32, dy: u32) {
        let (w, h) = (i64::from(img.width()), i64::from(img.height()));
        let (dx, dy) = (i64::from(dx), i64::from(dy));
        let [bx0, bx1, by0, by1] = self.bounds;
        let (x0, x1) = (bx0.max(dx), bx1.min(dx + w - 1));
        let (y0, y1) = (by0.max(dy), by1.min(dy + h - 1));
        let data = img.data_mut();
        for y in y0..=y1 {
            let row = ((y - dy) * w) as usize;
            // The quadrilateral is convex: its pixels on a row are one run.
            let mut inside = false;
            for x in x0..=x1 {
                if self.contains(x as f64, y as f64) {
                    data[row + (x - dx) as usize] = self.fill;
                    inside = true;
                } else if inside {
                    break;
                }
            }
        }
    }
}

/// The paint-out of a found face in `img` (with the earlier `masks` painted into it); `None` when its homography
/// is unusable.
fn face_mask(
    img: &GreyImage,
    masks: &[Mask],
    face: &MarkerFace,
    points: &[(u32, Point2<f64>)],
) -> Option<Mask> {
    let mut f = Vec::new();
    let mut px = Vec::new();
    for (id, q) in points {
        if let Some(p) = face.local_id(*id).and_then(|l| face.face_point(l)) {
            f.push(p);
            px.push(*q);
        }
    }
    let h = homography(&f, &px)?;
    let m = MASK_MARGIN_SQUARES * face.square_mm;
    let [l, s] = face.size_mm();
    let mut corners = [Point2::origin(); 4];
    for (c, &(x, y)) in
        corners
            .iter_mut()
            .zip(&[(-m, -m), (l + m, -m), (l + m, s + m), (-m, s + m)])
    {
        let q: Vector3<f64> = h * Vector3::new(x, y, 1.0);
        if q.z.abs() <= 0.0 {
            return None;
        }
        *c = Point2::new(q.x / q.z, q.y / q.z);
    }
    // A homography from a few nearly collinear points can throw corners far away: then nothing is painted.
    let (w, hgt) = (f64::from(img.width()), f64::from(img.height()));
    let sane = |c: &Point2<f64>| {
        c.x.is_finite() && c.y.is_finite() && c.x.abs() < 2.0 * w && c.y.abs() < 2.0 * hgt
    };
    if !corners.iter().all(sane) {
        return None;
    }
    // The fill: the median grey of the outline (as painted so far).
    let value = |x: u32, y: u32| {
        let v = img.get(x, y)?;
        let (fx, fy) = (f64::from(x), f64::from(y));
        Some(
            masks
                .iter()
                .rev()
                .find(|mk| mk.contains(fx, fy))
                .map_or(v, |mk| mk.fill),
        )
    };
    let mut outline = Vec::new();
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let n = ((b - a).norm().ceil() as usize).max(1);
        for i in 0..n {
            let p = a + (b - a) * (i as f64 / n as f64);
            if let Some(v) = value(p.x.round() as u32, p.y.round() as u32)
                && p.x >= 0.0
                && p.y >= 0.0
            {
                outline.push(v);
            }
        }
    }
    if outline.is_empty() {
        return None;
    }
    outline.sort_unstable();
    let fill = outline[outline.len() / 2];
    let area2: f64 = (0..4)
        .map(|k| {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            a.x * b.y - a.y * b.x
        })
        .sum();
    let (iw, ih) = (i64::from(img.width()), i64::from(img.height()));
    let lo = |v: f64| v.floor().max(0.0) as i64;
    let xs = corners.iter().map(|c| c.x);
    let ys = corners.iter().map(|c| c.y);
    let bounds = [
        lo(xs.clone().fold(f64::MAX, f64::min)),
        xs.fold(f64::MIN, f64::max).ceil().min((iw - 1) as f64) as i64,
        lo(ys.clone().fold(f64::MAX, f64::min)),
        ys.fold(f64::MIN, f64::max).ceil().min((ih - 1) as f64) as i64,
    ];
    Some(Mask {
        corners,
        sign: area2.signum(),
        fill,
        bounds,
    })
}

/// The ROI of a face from its predicted pixels; `None` when fewer than two of its vertices are predicted inside.
fn face_roi(
    face: &MarkerFace,
    predicted: &[(u32, Point2<f64>)],
    camera: &CameraModel,
    margin_squares: f64,
) -> Option<Roi> {
    let pts: Vec<Point2<f64>> = predicted
        .iter()
        .filter(|(id, _)| face.local_id(*id).is_some())
        .map(|(_, p)| *p)
        .collect();
    if pts
        .iter()
        .filter(|p| camera.contains_pixel(p.x, p.y))
        .count()
        < 2
    {
        return None;
    }
    let xmin = pts.iter().map(|p| p.x).fold(f64::MAX, f64::min);
    let xmax = pts.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let ymin = pts.iter().map(|p| p.y).fold(f64::MAX, f64::min);
    let ymax = pts.iter().map(|p| p.y).fold(f64::MIN, f64::max);
    // Square size in pixels: the face's extent over its squares along.
    let square_px = ((xmax - xmin).hypot(ymax - ymin)) / f64::from(face.squares_long).max(1.0);
    let m = margin_squares * square_px;
    // At least MIN_ROI_SIDE_PX on each side, so that the strip detector also searches at half resolution.
    let grow = |lo: f64, hi: f64| {
        let extra = 0.5 * (MIN_ROI_SIDE_PX - (hi - lo)).max(0.0);
        (lo - extra, hi + extra)
    };
    let (xa, xb) = grow(xmin - m, xmax + m);
    let (ya, yb) = grow(ymin - m, ymax + m);
    let clamp = |v: f64, hi: u32| v.clamp(0.0, f64::from(hi)) as u32;
    // An even origin: the crop's half-resolution pixels are then the whole image's, and so are its saddles.
    let even = |v: u32| v & !1;
    let roi = Roi {
        x0: even(clamp(xa.floor(), camera.width())),
        y0: even(clamp(ya.floor(), camera.height())),
        x1: clamp(xb.ceil() + 1.0, camera.width()),
        y1: clamp(yb.ceil() + 1.0, camera.height()),
    };
    (roi.x1 > roi.x0 && roi.y1 > roi.y0).then_some(roi)
}

fn to_points(det: &StripDetection, face: &MarkerFace, dx: f64, dy: f64) -> Vec<(u32, Point2<f64>)> {
    det.points
        .iter()
        .map(|p| {
            (
                face.id_offset + p.id,
                Point2::new(p.xy[0] + dx, p.xy[1] + dy),
            )
        })
        .collect()
}

/// The identified points of every face in one image, with an optional prediction (`camera_from_probe` mapped into
/// this camera's frame already).
fn detect_image(
    img: &GreyImage,
    camera: &CameraModel,
    marker: &ProbeMarker,
    predicted_camera_from_probe: Option<&Isometry3<f64>>,
    config: &DetectConfig,
    report: &mut SearchReport,
) -> Result<Vec<(u32, Point2<f64>)>> {
    let predicted = predicted_camera_from_probe.map(|t| predicted_pixels(camera, t, marker));
    let strip_config = lusar_vision::StripConfig::from(&config.detector);
    let mut out = Vec::new();
    // Paint-outs of the faces found so far, and the whole image with them painted (made when first needed).
    let mut masks: Vec<Mask> = Vec::new();
    let mut work: Option<(GreyImage, usize)> = None;
    // Faces in search order, each with the number of faces painted out when it was missed: a missed face is
    // searched once more after another face has been painted out (the longest saddle row in the image, which
    // the strip detector takes, may have been that face's: a sharp 6x2 beside a dim, foreshortened 7x2).
    let mut order: Vec<(usize, Option<usize>)> = search_order(marker)
        .into_iter()
        .map(|f| (f, None))
        .collect();
    let mut painted = 0usize;
    let mut next = 0;
    while let Some(&(fi, missed_at)) = order.get(next) {
        next += 1;
        if missed_at == Some(painted) {
            continue;
        }
        let face = &marker.faces[fi];
        let spec = strip_spec(face)?;
        let mut found = None;
        if let Some(pred) = &predicted
            && let Some(roi) = face_roi(face, pred, camera, config.roi_margin_squares)
            && let Some(mut sub) = crop(img, &roi)
        {
            for mk in &masks {
                mk.apply(&mut sub, roi.x0, roi.y0);
            }
            report.roi_searches += 1;
            if let Some(det) = detect_strip(&sub, &spec, &strip_config)? {
                let pts = to_points(&det, face, f64::from(roi.x0), f64::from(roi.y0));
                // A symmetric face's labelling is decided later (`symmetry::resolve_symmetric`), so either turn agrees.
                let turned: Vec<(u32, Point2<f64>)> = pts
                    .iter()
                    .map(|(id, q)| (face.id_offset + half_turn(face, id - face.id_offset), *q))
                    .collect();
                if agrees(&pts, pred) || (is_symmetric(face) && agrees(&turned, pred)) {
                    report.roi_hits += 1;
                    found = Some(pts);
                } else {
                    report.roi_vetoes += 1;
                }
            }
        }
        if found.is_none() {
            report.full_searches += 1;
            let searched = if masks.is_empty() {
                img
            } else {
                let (w, applied) = work.get_or_insert_with(|| (img.clone(), 0));
                for mk in &masks[*applied..] {
                    mk.apply(w, 0, 0);
                }
                *applied = masks.len();
                &*w
            };
            found = detect_strip(searched, &spec, &strip_config)?
                .map(|d| to_points(&d, face, 0.0, 0.0));
        }
        if let Some(pts) = found {
            if let Some(mk) = face_mask(img, &masks, face, &pts) {
                masks.push(mk);
            }
            out.extend(pts);
            painted += 1;
        } else if missed_at.is_none() {
            order.push((fi, Some(painted)));
        }
    }
    Ok(out)
}

/// Detects the marker's faces in a stereo pair (see the module documentation). `prediction` is a predicted
/// `camera_from_probe` (left camera) whose ROIs are searched first.
pub fn detect_marker(
    rig: &StereoRig,
    marker: &ProbeMarker,
    left: &GreyImage,
    right: &GreyImage,
    prediction: Option<&Isometry3<f64>>,
    config: &DetectConfig,
) -> Result<(MarkerObservations, SearchReport)> {
    check_image_sizes(rig, left, right)?;
    if config.pixel_aspect != 1.0 {
        let a = config.pixel_aspect;
        let square = DetectConfig {
            pixel_aspect: 1.0,
            ..config.clone()
        };
        let (obs, report) = detect_marker(
            &pixel_aspect::stretched_rig(rig, a)?,
            marker,
            &pixel_aspect::stretched_image(left, a)?,
            &pixel_aspect::stretched_image(right, a)?,
            prediction,
            &square,
        )?;
        return Ok((pixel_aspect::to_field(&obs, a), report));
    }
    if !(config.roi_margin_squares.is_finite() && config.roi_margin_squares >= 0.0) {
        return Err(TrackingError::InvalidInput(format!(
            "roi_margin_squares must be finite and >= 0, got {}",
            config.roi_margin_squares
        )));
    }
    let mut report = SearchReport::default();
    let right_pred = prediction.map(|p| rig.right_from_left * p);
    let l = detect_image(left, &rig.left, marker, prediction, config, &mut report)?;
    let r = detect_image(
        right,
        &rig.right,
        marker,
        right_pred.as_ref(),
        config,
        &mut report,
    )?;
    let (l, r) = symmetry::resolve_symmetric(rig, marker, [left, right], l, r, &mut report);
    let mut obs = MarkerObservations::new();
    for (side, pts) in [(Side::Left, l), (Side::Right, r)] {
        for (id, q) in pts {
            obs.set(id, side, q);
        }
    }
    Ok((obs, report))
}
