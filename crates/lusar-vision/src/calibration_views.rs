//! Detections to calibration views: what `lusar calibrate camera|stereo` and every test that calibrates from
//! images do between the detector and the solver, in one place.
//!
//! # Mathematics and conventions
//! - A detected inner corner `(c, r)` of a board with squares of side `s` (mm) is the board point
//!   `(s·c, s·r, 0)`: the board frame has its origin at corner `(0, 0)`, x along the columns, y along the rows, z into
//!   the board (OpenCV's object points). Its id is the detector's (`r·cols + c`), so partial views keep their corners'
//!   identities.
//! - A view is named after its image file's stem; a stereo pair is named `left+right` (one name per pair, so the
//!   solver pairs and reports them by pair).
//! - One camera's images have one size: the first image's size is the camera's, and any other size is refused with
//!   both files named ([`VisionError::ImageSizeMismatch`]).
//! - A stereo pair is kept when both images show the board; its two views keep only the corner ids seen in both
//!   images (a partial board can show different corners to the two cameras), and a pair with fewer than
//!   [`MIN_PAIR_POINTS`] common corners is left out. Pairs left out are listed with the reason, never dropped
//!   silently.

use std::path::{Path, PathBuf};

use lusar_camera::calibration::CalibrationView;
use nalgebra::{Point2, Point3};

use crate::board::BoardSpec;
use crate::detector::{BoardDetection, BoardDetector};
use crate::error::{Result, VisionError};
use crate::image::GreyImage;

/// Fewest corners common to both views of a stereo pair for the pair to be kept: a homography per camera needs
/// four points (two constraints each for its eight degrees of freedom).
pub const MIN_PAIR_POINTS: usize = 4;

/// The view name of an image: its file stem (the whole path when it has none).
pub fn view_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// The calibration view of one detection: board points `(square·col, square·row, 0)` in mm, the corners' pixels
/// and their ids.
pub fn calibration_view(
    name: impl Into<String>,
    detection: &BoardDetection,
    square: f64,
) -> CalibrationView {
    let corners = &detection.corners;
    CalibrationView::with_ids(
        name,
        corners
            .iter()
            .map(|c| Point3::new(square * f64::from(c.col), square * f64::from(c.row), 0.0))
            .collect(),
        corners
            .iter()
            .map(|c| Point2::new(c.xy[0], c.xy[1]))
            .collect(),
        corners.iter().map(|c| c.id).collect(),
    )
}

/// One image searched for the board.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageDetection {
    /// The image file.
    pub path: PathBuf,
    /// Its size in pixels `(width, height)`.
    pub size: (u32, u32),
    /// Its view, `None` when the board is not in the image.
    pub view: Option<CalibrationView>,
}

/// Loads an image and detects the board in it (complete or partial boards are both kept).
///
/// # Errors
/// The image cannot be read or decoded, the board specification or square is invalid
/// ([`VisionError::InvalidSquare`] for a square that is not a positive length), or the detector refuses the input.
pub fn detect_in_image(
    path: &Path,
    board: &BoardSpec,
    square: f64,
    detector: &dyn BoardDetector,
) -> Result<ImageDetection> {
    check_square(square)?;
    let image = GreyImage::load(path)?;
    let size = (image.width(), image.height());
    let view = detector
        .detect(&image, board)?
        .map(|d| calibration_view(view_name(path), &d, square));
    Ok(ImageDetection {
        path: path.to_path_buf(),
        size,
        view,
    })
}

fn check_square(square: f64) -> Result<()> {
    if square > 0.0 && square.is_finite() {
        Ok(())
    } else {
        Err(VisionError::InvalidSquare { square })
    }
}

/// One camera's views from its images.
#[derive(Debug, Clone, PartialEq)]
pub struct MonoViews {
    /// The views of the images that show the board, in image order.
    pub views: Vec<CalibrationView>,
    /// The camera's image size `(width, height)` (`(0, 0)` when no image was given).
    pub image_size: (u32, u32),
    /// How many images were given.
    pub images_given: usize,
    /// The images that show no board.
    pub without_board: Vec<PathBuf>,
}

/// Collects one camera's detections into views, checking that all its images have one size.
///
/// # Errors
/// [`VisionError::ImageSizeMismatch`] naming the first image whose size differs from the first image's.
pub fn mono_views(detections: Vec<ImageDetection>) -> Result<MonoViews> {
    let images_given = detections.len();
    let image_size = common_size(detections.iter().map(|d| (d.path.as_path(), d.size)))?;
    let mut views = Vec::new();
    let mut without_board = Vec::new();
    for d in detections {
        match d.view {
            Some(v) => views.push(v),
            None => without_board.push(d.path),
        }
    }
    Ok(MonoViews {
        views,
        image_size,
        images_given,
        without_board,
    })
}

/// A stereo pair left out of the calibration, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct PairLeftOut {
    /// The left image.
    pub left: PathBuf,
    /// The right image.
    pub right: PathBuf,
    /// Why: the board missing from one or both images, or too few corners seen by both.
    pub reason: String,
}

/// A stereo rig's views from its image pairs: `left[i]` and `right[i]` pair up (same name, same ids in the same
/// order), as `lusar_camera::calibration::check_stereo_pairing` requires.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoViews {
    /// Left views of the kept pairs.
    pub left: Vec<CalibrationView>,
    /// Right views of the kept pairs.
    pub right: Vec<CalibrationView>,
    /// The image size of both cameras `(width, height)` (`(0, 0)` when no pair was given).
    pub image_size: (u32, u32),
    /// How many pairs were given.
    pub pairs_given: usize,
    /// The pairs left out, with their reasons.
    pub left_out: Vec<PairLeftOut>,
}

/// Pairs left and right detections in order into stereo views (see the module documentation).
///
/// # Errors
/// [`VisionError::PairCount`] when the lists differ in length; [`VisionError::ImageSizeMismatch`] when any image
/// (of either camera) differs in size from the first left image.
pub fn stereo_views(left: Vec<ImageDetection>, right: Vec<ImageDetection>) -> Result<StereoViews> {
    if left.len() != right.len() {
        return Err(VisionError::PairCount {
            left: left.len(),
            right: right.len(),
        });
    }
    let pairs_given = left.len();
    let image_size = common_size(
        left.iter()
            .zip(&right)
            .flat_map(|(l, r)| [(l.path.as_path(), l.size), (r.path.as_path(), r.size)]),
    )?;
    let mut out = StereoViews {
        left: Vec::new(),
        right: Vec::new(),
        image_size,
        pairs_given,
        left_out: Vec::new(),
    };
    for (l, r) in left.into_iter().zip(right) {
        let (lv, rv) = match (l.view, r.view) {
            (Some(lv), Some(rv)) => (lv, rv),
            (lv, rv) => {
                let reason = match (lv.is_some(), rv.is_some()) {
                    (false, false) => "no board in either image",
                    (true, false) => "no board in the right image",
                    _ => "no board in the left image",
                };
                out.left_out.push(PairLeftOut {
                    left: l.path,
                    right: r.path,
                    reason: reason.into(),
                });
                continue;
            }
        };
        let name = format!("{}+{}", lv.name, rv.name);
        let (lv, rv) = common_corners(name, &lv, &rv);
        if lv.len() < MIN_PAIR_POINTS {
            out.left_out.push(PairLeftOut {
                left: l.path,
                right: r.path,
                reason: format!(
                    "only {} corners seen in both images (at least {MIN_PAIR_POINTS} needed)",
                    lv.len()
                ),
            });
            continue;
        }
        out.left.push(lv);
        out.right.push(rv);
    }
    Ok(out)
}

/// The two views restricted to the ids both hold, in increasing id order, under one name.
fn common_corners(
    name: String,
    l: &CalibrationView,
    r: &CalibrationView,
) -> (CalibrationView, CalibrationView) {
    let mut li: Vec<usize> = (0..l.len()).collect();
    li.sort_by_key(|&k| l.point_ids[k]);
    let mut ri: Vec<usize> = (0..r.len()).collect();
    ri.sort_by_key(|&k| r.point_ids[k]);
    let (mut a, mut b) = (0, 0);
    let mut keep = Vec::new();
    while a < li.len() && b < ri.len() {
        let (ia, ib) = (l.point_ids[li[a]], r.point_ids[ri[b]]);
        match ia.cmp(&ib) {
            std::cmp::Ordering::Less => a += 1,
            std::cmp::Ordering::Greater => b += 1,
            std::cmp::Ordering::Equal => {
                keep.push((li[a], ri[b]));
                a += 1;
                b += 1;
            }
        }
    }
    let pick = |v: &CalibrationView, ks: &mut dyn Iterator<Item = usize>| {
        let ks: Vec<usize> = ks.collect();
        CalibrationView::with_ids(
            name.clone(),
            ks.iter().map(|&k| v.board_points[k]).collect(),
            ks.iter().map(|&k| v.image_points[k]).collect(),
            ks.iter().map(|&k| v.point_ids[k]).collect(),
        )
    };
    (
        pick(l, &mut keep.iter().map(|p| p.0)),
        pick(r, &mut keep.iter().map(|p| p.1)),
    )
}

/// The one size of a list of images, or the first that differs.
fn common_size<'a>(sizes: impl Iterator<Item = (&'a Path, (u32, u32))>) -> Result<(u32, u32)> {
    let mut first: Option<(&Path, (u32, u32))> = None;
    for (path, size) in sizes {
        match first {
            None => first = Some((path, size)),
            Some((first_path, first_size)) if first_size != size => {
                return Err(VisionError::ImageSizeMismatch {
                    path: path.to_path_buf(),
                    size,
                    first: first_path.to_path_buf(),
                    first_size,
                });
            }
            Some(_) => {}
        }
    }
    Ok(first.map(|(_, s)| s).unwrap_or((0, 0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::Corner;

    fn detection(board: BoardSpec, ids: &[u32]) -> BoardDetection {
        BoardDetection {
            board,
            corners: ids
                .iter()
                .map(|&id| {
                    let (col, row) = board.col_row(id);
                    Corner {
                        id,
                        col,
                        row,
                        xy: [10.0 * f64::from(col) + 0.25, 10.0 * f64::from(row) - 0.5],
                        contrast: 100.0,
                    }
                })
                .collect(),
        }
    }

    fn image(path: &str, size: (u32, u32), view: Option<CalibrationView>) -> ImageDetection {
        ImageDetection {
            path: PathBuf::from(path),
            size,
            view,
        }
    }

    #[test]
    fn board_points_are_square_times_grid_position_with_the_detector_ids() {
        let board = BoardSpec::new(9, 6).unwrap();
        let v = calibration_view("a", &detection(board, &[0, 1, 9, 53]), 2.5);
        assert_eq!(v.point_ids, vec![0, 1, 9, 53]);
        assert_eq!(v.board_points[1], Point3::new(2.5, 0.0, 0.0));
        assert_eq!(v.board_points[2], Point3::new(0.0, 2.5, 0.0));
        assert_eq!(v.board_points[3], Point3::new(20.0, 12.5, 0.0));
        assert_eq!(v.image_points[3], Point2::new(80.25, 49.5));
        assert_eq!(v.name, "a");
    }

    #[test]
    fn a_second_image_size_is_refused_naming_both_files() {
        let e = mono_views(vec![
            image("a.png", (640, 480), None),
            image("b.png", (640, 480), None),
            image("c.png", (320, 240), None),
        ])
        .unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("c.png") && msg.contains("a.png"), "{msg}");
        assert!(matches!(
            e,
            VisionError::ImageSizeMismatch {
                size: (320, 240),
                ..
            }
        ));
    }

    #[test]
    fn images_without_a_board_are_listed_not_dropped() {
        let board = BoardSpec::new(9, 6).unwrap();
        let v = calibration_view("a", &detection(board, &[0, 1, 2, 3]), 1.0);
        let m = mono_views(vec![
            image("a.png", (64, 48), Some(v)),
            image("b.png", (64, 48), None),
        ])
        .unwrap();
        assert_eq!(
            (m.views.len(), m.images_given, m.image_size),
            (1, 2, (64, 48))
        );
        assert_eq!(m.without_board, vec![PathBuf::from("b.png")]);
    }

    #[test]
    fn stereo_pairs_keep_the_common_corners_under_one_name() {
        let board = BoardSpec::new(9, 6).unwrap();
        let l = calibration_view("l1", &detection(board, &[0, 1, 2, 3, 4, 5, 20]), 1.0);
        let r = calibration_view("r1", &detection(board, &[1, 2, 3, 4, 5, 6]), 1.0);
        let few_l = calibration_view("l2", &detection(board, &[0, 1, 2, 3]), 1.0);
        let few_r = calibration_view("r2", &detection(board, &[2, 3, 4, 5]), 1.0);
        let s = stereo_views(
            vec![
                image("l1.png", (64, 48), Some(l)),
                image("l2.png", (64, 48), Some(few_l)),
                image("l3.png", (64, 48), None),
            ],
            vec![
                image("r1.png", (64, 48), Some(r)),
                image("r2.png", (64, 48), Some(few_r)),
                image("r3.png", (64, 48), None),
            ],
        )
        .unwrap();
        assert_eq!(s.left.len(), 1);
        assert_eq!(s.left[0].point_ids, vec![1, 2, 3, 4, 5]);
        assert_eq!(s.right[0].point_ids, s.left[0].point_ids);
        assert_eq!(s.left[0].name, "l1+r1");
        assert_eq!(s.right[0].name, "l1+r1");
        assert_eq!(s.left[0].image_points[0], Point2::new(10.25, -0.5));
        assert_eq!(s.left_out.len(), 2);
        assert!(
            s.left_out[0].reason.contains("only 2 corners"),
            "{:?}",
            s.left_out
        );
        assert_eq!(s.left_out[1].reason, "no board in either image");
        lusar_camera::calibration::check_stereo_pairing(&s.left, &s.right).unwrap();
    }

    #[test]
    fn stereo_lists_of_different_lengths_and_sizes_are_refused() {
        assert!(matches!(
            stereo_views(vec![image("l.png", (4, 4), None)], vec![]),
            Err(VisionError::PairCount { left: 1, right: 0 })
        ));
        let e = stereo_views(
            vec![image("l.png", (64, 48), None)],
            vec![image("r.png", (64, 40), None)],
        )
        .unwrap_err();
        assert!(e.to_string().contains("r.png"), "{e}");
    }

    #[test]
    fn a_bad_square_is_refused_before_reading() {
        let board = BoardSpec::new(9, 6).unwrap();
        let det = crate::detector::CheckerboardDetector::default();
        for square in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = detect_in_image(Path::new("/no/such.png"), &board, square, &det).unwrap_err();
            assert!(matches!(e, VisionError::InvalidSquare { .. }), "{e}");
        }
    }
}
