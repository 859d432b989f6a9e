//! Corners found by other tools, as calibration input: lusar's point files (`.json`, `.csv`, docs/formats.md) or a
//! folder of OpenCV-style text files (one view per file, one `x y` per line in OpenCV's corner order, as
//! `findChessboardCorners` gives them and scikit-surgery and the OpenCV samples store them).
//!
//! Stereo views pair by name: a left view and a right view whose names differ only by the words `left` and `right`
//! (`left-1095` with `right-1095`, `cam_left_07` with `cam_right_07`, `v3` with `v3`) are one stereo view, whatever
//! order the files list them in. Views without a partner are left out, and said so. When the names give no pairing
//! (none match), the views pair in order, as before, if both sides have as many.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use lusar_camera::formats::points::PointViews;
use lusar_vision::BoardSpec;

use crate::failure::{BadInput, Failure};

/// Reads the corners of `path`: a `.json` or `.csv` point file, or a folder of OpenCV-style `.txt` files (which
/// need the board: `board` with its square size).
pub fn read_points(
    path: &Path,
    board: Option<BoardSpec>,
    image_size: Option<(u32, u32)>,
) -> Result<PointViews, Failure> {
    if path.is_dir() {
        let Some(board) = board else {
            return Err(Failure::BadInput(anyhow!(
                "{}: a folder of OpenCV-style x y files needs --board COLSxROWS (and --square)",
                path.display()
            )));
        };
        let files = text_files(path)?;
        return PointViews::read_opencv_txt(&files, &board, image_size)
            .map_err(anyhow::Error::from)
            .bad_input();
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let read = match ext.as_str() {
        "csv" => PointViews::read_csv(path),
        "json" => PointViews::read_json(path),
        _ => {
            return Err(Failure::BadInput(anyhow!(
                "{}: a point file must be .json or .csv, or a folder of OpenCV-style .txt files",
                path.display()
            )));
        }
    };
    read.map_err(anyhow::Error::from).bad_input()
}

/// The `.txt` files of `dir`, sorted by name; an error when there are none.
fn text_files(dir: &Path) -> Result<Vec<PathBuf>, Failure> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| anyhow!("cannot read the folder {}: {e}", dir.display()))
        .bad_input()?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case("txt"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Failure::BadInput(anyhow!(
            "{}: no .txt point files in the folder",
            dir.display()
        )));
    }
    Ok(files)
}

/// A view name without its side word: the first `word` (case-insensitive) removed.
fn side_free(name: &str, word: &str) -> String {
    let lower = name.to_ascii_lowercase();
    match lower.find(word) {
        Some(at) => format!("{}{}", &lower[..at], &lower[at + word.len()..]),
        None => lower,
    }
}

/// Pairs the views of the two sides by name (see the module documentation): the two sides reordered so that view
/// `i` of each is one stereo view, named by what the two names share (`1095` for `left-1095` and `right-1095`; a
/// name found on both sides stays), and a note naming the views left out (empty when none were).
pub fn pair_by_name(
    left: PointViews,
    right: PointViews,
) -> Result<(PointViews, PointViews, String), Failure> {
    let keys = |views: &PointViews, word: &str| -> Option<BTreeMap<String, usize>> {
        let mut map = BTreeMap::new();
        for (i, v) in views.views.iter().enumerate() {
            if map.insert(side_free(&v.name, word), i).is_some() {
                return None;
            }
        }
        Some(map)
    };
    let (Some(lk), Some(rk)) = (keys(&left, "left"), keys(&right, "right")) else {
        return by_order(left, right);
    };
    let common: Vec<(usize, usize)> = lk
        .iter()
        .filter_map(|(k, &i)| rk.get(k).map(|&j| (i, j)))
        .collect();
    if common.is_empty() {
        return by_order(left, right);
    }
    let unpaired: Vec<&str> = left
        .views
        .iter()
        .enumerate()
        .filter(|(i, _)| !common.iter().any(|(a, _)| a == i))
        .map(|(_, v)| v.name.as_str())
        .chain(
            right
                .views
                .iter()
                .enumerate()
                .filter(|(j, _)| !common.iter().any(|(_, b)| b == j))
                .map(|(_, v)| v.name.as_str()),
        )
        .collect();
    let note = if unpaired.is_empty() {
        String::new()
    } else {
        format!(
            "{} view(s) without a partner on the other side left out: {}",
            unpaired.len(),
            unpaired.join(", ")
        )
    };
    let mut order: Vec<(usize, usize)> = common;
    order.sort();
    let pick = |views: &PointViews, idx: &mut dyn Iterator<Item = usize>| PointViews {
        image_size: views.image_size,
        views: idx.map(|i| views.views[i].clone()).collect(),
    };
    let mut l = pick(&left, &mut order.iter().map(|p| p.0));
    let mut r = pick(&right, &mut order.iter().map(|p| p.1));
    // A stereo view has one name: what the two names share (`1095` for `left-1095` and `right-1095`).
    for (a, b) in l.views.iter_mut().zip(&mut r.views) {
        let key = side_free(&a.name, "left");
        let shared = key.trim_matches(|c: char| matches!(c, '-' | '_' | '.' | ' '));
        let name = if shared.is_empty() || a.name == b.name {
            a.name.clone()
        } else {
            shared.to_string()
        };
        a.name = name.clone();
        b.name = name;
    }
    Ok((l, r, note))
}

fn by_order(
    left: PointViews,
    right: PointViews,
) -> Result<(PointViews, PointViews, String), Failure> {
    if left.views.len() != right.views.len() {
        return Err(Failure::BadInput(anyhow!(
            "{} left views but {} right views, and their names do not pair them (names that differ only by \
             left/right do)",
            left.views.len(),
            right.views.len()
        )));
    }
    Ok((left, right, String::new()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use lusar_camera::formats::points::{PointView, ViewPoint};

    fn views(names: &[&str]) -> PointViews {
        PointViews {
            image_size: Some((640, 480)),
            views: names
                .iter()
                .enumerate()
                .map(|(k, n)| PointView {
                    name: n.to_string(),
                    points: vec![ViewPoint {
                        id: 0,
                        board: [0.0; 3],
                        image: [k as f64, 0.0],
                    }],
                })
                .collect(),
        }
    }

    fn names(v: &PointViews) -> Vec<&str> {
        v.views.iter().map(|v| v.name.as_str()).collect()
    }

    #[test]
    fn views_pair_by_frame_number_whatever_their_order() {
        let l = views(&["left-1095", "left-1096", "left-1097"]);
        let r = views(&["right-1097", "right-1095", "right-1096"]);
        let (l, r, note) = pair_by_name(l, r).unwrap();
        assert_eq!(names(&l), ["1095", "1096", "1097"]);
        assert_eq!(names(&r), names(&l));
        // Each right view is the one of its frame (pixel x was its place in the file).
        assert_eq!(r.views[0].points[0].image[0], 1.0);
        assert!(note.is_empty());
    }

    #[test]
    fn a_view_without_a_partner_is_left_out_and_named() {
        let l = views(&["cam_Left_07", "cam_Left_08"]);
        let r = views(&["cam_Right_08"]);
        let (l, r, note) = pair_by_name(l, r).unwrap();
        assert_eq!(names(&l), ["cam__08"]);
        assert_eq!(names(&r), ["cam__08"]);
        assert!(note.contains("cam_Left_07"), "{note}");
    }

    #[test]
    fn names_that_do_not_pair_fall_back_to_order_or_refuse() {
        let (l, r, _) = pair_by_name(views(&["a", "b"]), views(&["c", "d"])).unwrap();
        assert_eq!((names(&l), names(&r)), (vec!["a", "b"], vec!["c", "d"]));
        assert!(pair_by_name(views(&["a", "b"]), views(&["c"])).is_err());
    }
}
