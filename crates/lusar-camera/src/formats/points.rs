//! Point files: image points and board points per view, so that corners found by other tools can be calibrated.
//!
//! # JSON (`"format": "lusar-points"`, version 1)
//! ```text
//! {"format": "lusar-points", "version": 1, "image_size": [640, 480],
//!  "views": [{"name": "left01", "points": [{"id": 0, "board": [0, 0, 0], "image": [244.1, 94.2]}, ...]}]}
//! ```
//! `board` is in the board frame (mm, or the unit of the square size; z = 0 for a flat board), `image` in pixels with
//! `(0, 0)` the centre of the top-left pixel. `image_size` may be null.
//!
//! # CSV
//! One row per point, header `view,id,board_x,board_y,board_z,u,v` (columns in any order, found by name). Lines
//! starting with `#` are comments; a comment `# image_size: W H` gives the image size. Rows of one view need not be
//! contiguous; views keep the order of their first row. View names may not contain `,` or line breaks. The file
//! must end with a line break: a file cut inside a number would otherwise read as a shorter, wrong number.
//!
//! # OpenCV-style text
//! One file per view, one corner per line as `x y` (spaces or a comma between), in the row-major order of OpenCV's
//! `findChessboardCorners`; the board points follow from a [`BoardSpec`]: corner `id = row · cols + col` is at
//! `(col · square, row · square, 0)`. The view is named after the file stem.
//!
//! # Checks (every reader)
//! Finite numbers, ids unique within a view, view names unique, at least `MIN_POINTS_PER_VIEW` (4) points per view.
//! Errors are [`CameraError::BadRecord`] with the file and line (CSV and text: the line; JSON: serde_json's line and
//! column for syntax errors, the view and point for the checks above).

use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::atomic::{read_text, write_atomic};
use crate::error::{CameraError, Cause, Result};

/// The board of OpenCV-style text files: lusar-geometry's, shared with the detector (`lusar_vision::BoardSpec`).
pub use lusar_geometry::board::BoardSpec;

/// `format` of a JSON point file.
pub(crate) const POINTS_FORMAT: &str = "lusar-points";
/// The JSON version handled.
pub(crate) const POINTS_VERSION: u32 = 1;
/// Fewest points a view may have: a plane-to-image homography (Zhang's initialisation) needs four.
pub(crate) const MIN_POINTS_PER_VIEW: usize = 4;
/// The CSV header the writer emits (and the columns the reader requires).
pub(crate) const CSV_HEADER: [&str; 7] = ["view", "id", "board_x", "board_y", "board_z", "u", "v"];
/// The comment that carries the image size in a CSV file.
const CSV_SIZE_COMMENT: &str = "image_size:";

/// One corner: its id, board coordinates and pixel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewPoint {
    /// Corner id, unique within a view (the same physical corner has the same id in every view).
    pub id: u32,
    /// Board coordinates `[X, Y, Z]` (mm or board units).
    pub board: [f64; 3],
    /// Pixel `[u, v]`.
    pub image: [f64; 2],
}

/// The corners seen in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointView {
    /// View name (usually the image's file stem).
    pub name: String,
    /// Its corners.
    pub points: Vec<ViewPoint>,
}

/// All views of a calibration data set.
#[derive(Debug, Clone, PartialEq)]
pub struct PointViews {
    /// `(width, height)` in pixels, if known.
    pub image_size: Option<(u32, u32)>,
    /// The views.
    pub views: Vec<PointView>,
}

#[derive(Debug, Serialize, Deserialize)]
struct PointsFile {
    format: String,
    version: u32,
    #[serde(default)]
    image_size: Option<[u32; 2]>,
    views: Vec<PointView>,
}

fn record_error(
    path: &Path,
    line: u64,
    what: impl Into<String>,
    reason: impl Into<String>,
) -> CameraError {
    CameraError::BadRecord {
        path: path.to_path_buf(),
        line,
        what: what.into(),
        reason: reason.into(),
    }
}

fn real(v: f64) -> String {
    format!("{v:?}")
}

impl PointViews {
    /// Checks the rules of the module documentation; `lines[v][p]` (when given) is the line of view `v`'s point `p`.
    fn check(&self, source: &Path, lines: Option<&[Vec<u64>]>) -> Result<()> {
        let line = |v: usize, p: usize| lines.and_then(|l| l.get(v)?.get(p).copied()).unwrap_or(0);
        if let Some((w, h)) = self.image_size
            && (w == 0 || h == 0)
        {
            return Err(record_error(
                source,
                0,
                "image_size",
                format!("{w}x{h} is empty"),
            ));
        }
        let mut names = HashSet::new();
        for (vi, view) in self.views.iter().enumerate() {
            let first = line(vi, 0);
            if !names.insert(view.name.as_str()) {
                return Err(record_error(
                    source,
                    first,
                    format!("view '{}'", view.name),
                    "view name used twice",
                ));
            }
            if view.points.len() < MIN_POINTS_PER_VIEW {
                return Err(record_error(
                    source,
                    first,
                    format!("view '{}'", view.name),
                    format!(
                        "{} points; a view needs at least {MIN_POINTS_PER_VIEW}",
                        view.points.len()
                    ),
                ));
            }
            let mut ids = HashMap::new();
            for (pi, p) in view.points.iter().enumerate() {
                let what = || format!("view '{}' point {pi} (id {})", view.name, p.id);
                if let Some(prev) = ids.insert(p.id, pi) {
                    return Err(record_error(
                        source,
                        line(vi, pi),
                        what(),
                        format!("id {} already used by point {prev}", p.id),
                    ));
                }
                if p.board.iter().chain(p.image.iter()).any(|v| !v.is_finite()) {
                    return Err(record_error(
                        source,
                        line(vi, pi),
                        what(),
                        "non-finite coordinate",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Total number of points.
    pub fn num_points(&self) -> usize {
        self.views.iter().map(|v| v.points.len()).sum()
    }

    /// Reads JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        let f: PointsFile = serde_json::from_str(text).map_err(|e| CameraError::Json {
            path: source.to_path_buf(),
            line: e.line(),
            column: e.column(),
            source: Cause::new(e),
        })?;
        if f.format != POINTS_FORMAT {
            return Err(record_error(
                source,
                0,
                "format",
                format!("'{}' is not '{POINTS_FORMAT}'", f.format),
            ));
        }
        if f.version != POINTS_VERSION {
            return Err(record_error(
                source,
                0,
                "version",
                format!("{} is not supported ({POINTS_VERSION} is)", f.version),
            ));
        }
        let out = PointViews {
            image_size: f.image_size.map(|s| (s[0], s[1])),
            views: f.views,
        };
        out.check(source, None)?;
        Ok(out)
    }

    /// Reads a JSON point file.
    pub fn read_json(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_json_str(&read_text(path)?, path)
    }

    /// The JSON text (checked first).
    pub fn to_json_string(&self) -> Result<String> {
        self.check(Path::new("<points>"), None)?;
        let f = PointsFile {
            format: POINTS_FORMAT.into(),
            version: POINTS_VERSION,
            image_size: self.image_size.map(|(w, h)| [w, h]),
            views: self.views.clone(),
        };
        let mut s = serde_json::to_string_pretty(&f).map_err(|e| CameraError::Write {
            path: "<points>".into(),
            source: crate::error::Cause::new(e),
        })?;
        s.push('\n');
        Ok(s)
    }

    /// Writes a JSON point file atomically; never replaces a file unless `overwrite`.
    pub fn write_json(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(path.as_ref(), self.to_json_string()?.as_bytes(), overwrite)
    }

    /// Reads CSV text; `source` names it in errors.
    pub fn from_csv_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        let source = source.as_ref();
        let mut columns: Option<[usize; 7]> = None;
        let mut n_fields = 0;
        let mut image_size = None;
        let mut views: Vec<PointView> = Vec::new();
        let mut lines: Vec<Vec<u64>> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let ln = i as u64 + 1;
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            if let Some(comment) = line.strip_prefix('#') {
                if let Some(size) = comment.trim().strip_prefix(CSV_SIZE_COMMENT) {
                    let v: Vec<&str> = size.split_whitespace().collect();
                    let parsed = match v.as_slice() {
                        [w, h] => w.parse::<u32>().ok().zip(h.parse::<u32>().ok()),
                        _ => None,
                    };
                    image_size = Some(parsed.ok_or_else(|| {
                        record_error(
                            source,
                            ln,
                            "image_size comment",
                            format!("'{}' is not 'W H'", size.trim()),
                        )
                    })?);
                }
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let Some(cols) = columns else {
                let mut idx = [0usize; 7];
                for (k, name) in CSV_HEADER.iter().enumerate() {
                    idx[k] = fields.iter().position(|f| f == name).ok_or_else(|| {
                        record_error(
                            source,
                            ln,
                            "header",
                            format!(
                                "missing column '{name}' (expected {})",
                                CSV_HEADER.join(",")
                            ),
                        )
                    })?;
                }
                columns = Some(idx);
                n_fields = fields.len();
                continue;
            };
            if fields.len() != n_fields {
                return Err(record_error(
                    source,
                    ln,
                    "row",
                    format!(
                        "{} fields, the header has {n_fields} (truncated or extra column?)",
                        fields.len()
                    ),
                ));
            }
            let num = |k: usize| -> Result<f64> {
                let text = fields[cols[k]];
                let v: f64 = text.parse().map_err(|_| {
                    record_error(
                        source,
                        ln,
                        format!("column {}", CSV_HEADER[k]),
                        format!("'{text}' is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(record_error(
                        source,
                        ln,
                        format!("column {}", CSV_HEADER[k]),
                        format!("'{text}' is not finite"),
                    ));
                }
                Ok(v)
            };
            let id_text = fields[cols[1]];
            let id: u32 = id_text.parse().map_err(|_| {
                record_error(
                    source,
                    ln,
                    "column id",
                    format!("'{id_text}' is not a non-negative integer"),
                )
            })?;
            let name = fields[cols[0]];
            if name.is_empty() {
                return Err(record_error(source, ln, "column view", "empty view name"));
            }
            let point = ViewPoint {
                id,
                board: [num(2)?, num(3)?, num(4)?],
                image: [num(5)?, num(6)?],
            };
            let v = *index.entry(name.to_string()).or_insert_with(|| {
                views.push(PointView {
                    name: name.to_string(),
                    points: Vec::new(),
                });
                lines.push(Vec::new());
                views.len() - 1
            });
            views[v].points.push(point);
            lines[v].push(ln);
        }
        // A file cut inside a number still parses (`50.2857` for `50.285714285714285`): without its final line
        // break, the last row cannot be told from a truncated one, so it is refused.
        let all: Vec<&str> = text.lines().collect();
        if let Some(last) = all.iter().rposition(|l| !l.trim().is_empty())
            && !text.ends_with('\n')
            && !all[last].trim_start().starts_with('#')
        {
            return Err(record_error(
                source,
                last as u64 + 1,
                "row",
                "the last line has no line break: the file may be truncated",
            ));
        }
        if columns.is_none() {
            return Err(record_error(
                source,
                0,
                "header",
                format!("no header line '{}' (empty file?)", CSV_HEADER.join(",")),
            ));
        }
        let out = PointViews { image_size, views };
        out.check(source, Some(&lines))?;
        Ok(out)
    }

    /// Reads a CSV point file.
    pub fn read_csv(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_csv_str(&read_text(path)?, path)
    }

    /// The CSV text (checked first; view names with `,`, a leading `#` or line breaks are refused).
    pub fn to_csv_string(&self) -> Result<String> {
        let src = Path::new("<points>");
        self.check(src, None)?;
        let mut s = String::from(
            "# lusar points: board in mm (or board units), pixels with (0,0) the centre of the top-left pixel\n",
        );
        if let Some((w, h)) = self.image_size {
            let _ = writeln!(s, "# {CSV_SIZE_COMMENT} {w} {h}");
        }
        let _ = writeln!(s, "{}", CSV_HEADER.join(","));
        for view in &self.views {
            let n = &view.name;
            if n.contains([',', '\n', '\r']) || n.trim() != n || n.starts_with('#') {
                return Err(record_error(
                    src,
                    0,
                    format!("view '{n}'"),
                    "a CSV view name may not hold ',' or line breaks, start with '#' or have outer spaces",
                ));
            }
            for p in &view.points {
                let _ = writeln!(
                    s,
                    "{n},{},{},{},{},{},{}",
                    p.id,
                    real(p.board[0]),
                    real(p.board[1]),
                    real(p.board[2]),
                    real(p.image[0]),
                    real(p.image[1])
                );
            }
        }
        Ok(s)
    }

    /// Writes a CSV point file atomically; never replaces a file unless `overwrite`.
    pub fn write_csv(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(path.as_ref(), self.to_csv_string()?.as_bytes(), overwrite)
    }

    /// Reads one OpenCV-style text file (`x y` per line) as a view named `name`; `source` names it in errors. The
    /// file must hold exactly `board.len()` corners.
    pub fn view_from_opencv_txt_str(
        text: &str,
        source: impl AsRef<Path>,
        name: &str,
        board: &BoardSpec,
    ) -> Result<PointView> {
        let source = source.as_ref();
        board.validate().map_err(|e| CameraError::RefusedRecord {
            path: source.to_path_buf(),
            line: 0,
            what: "board".into(),
            source: Cause::new(e),
        })?;
        let mut points = Vec::new();
        let mut lines = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let ln = i as u64 + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let f: Vec<&str> = line
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|s| !s.is_empty())
                .collect();
            let [x, y] = f.as_slice() else {
                return Err(record_error(
                    source,
                    ln,
                    "corner",
                    format!("expected 'x y', got {} fields", f.len()),
                ));
            };
            let parse = |t: &str| -> Result<f64> {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        record_error(
                            source,
                            ln,
                            "corner",
                            format!("'{t}' is not a finite number"),
                        )
                    })
            };
            let id = u32::try_from(points.len())
                .map_err(|_| record_error(source, ln, "corner", "too many corners"))?;
            points.push(ViewPoint {
                id,
                board: board.point(id),
                image: [parse(x)?, parse(y)?],
            });
            lines.push(ln);
        }
        if points.len() != board.len() {
            return Err(record_error(
                source,
                lines.last().copied().unwrap_or(0),
                "file",
                format!(
                    "{} corners, the {}x{} board has {}",
                    points.len(),
                    board.cols,
                    board.rows,
                    board.len()
                ),
            ));
        }
        let view = PointView {
            name: name.to_string(),
            points,
        };
        PointViews {
            image_size: None,
            views: vec![view.clone()],
        }
        .check(source, Some(&[lines]))?;
        Ok(view)
    }

    /// Reads OpenCV-style text files, one view per file, named after the file stem.
    pub fn read_opencv_txt(
        paths: &[PathBuf],
        board: &BoardSpec,
        image_size: Option<(u32, u32)>,
    ) -> Result<Self> {
        let mut views = Vec::with_capacity(paths.len());
        for p in paths {
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            views.push(Self::view_from_opencv_txt_str(
                &read_text(p)?,
                p,
                &name,
                board,
            )?);
        }
        let out = PointViews { image_size, views };
        out.check(
            paths.first().map_or(Path::new("<none>"), |p| p.as_path()),
            None,
        )?;
        Ok(out)
    }
}
