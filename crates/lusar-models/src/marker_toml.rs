//! TOML files for marker models: the probe's faces and the phantom's fiducials.
//!
//! # Format
//! ```toml
//! kind = "probe-marker"                   # or "phantom-fiducials"
//! name = "pick-up LUS transducer"
//!
//! [[face]]                                # one per face (probe-marker)
//! name = "6x2"
//! squares = [6, 2]                        # along, across
//! square_mm = 3.175
//! first_square = "dark"                   # optional, default "dark"
//! id_offset = 0                           # optional, default 0
//! probe_from_face = [[1.0, 0.0, 0.0, -9.525], [0.0, 0.766, 0.643, 3.3], [0.0, -0.643, 0.766, -12.7], [0.0, 0.0, 0.0, 1.0]]
//! ```
//!
//! ```toml
//! kind = "phantom-fiducials"
//! name = "N-wire phantom"
//! diameter_mm = 6.0
//!
//! [[fiducial]]
//! name = "F1"
//! position = [0.0, 0.0, 0.0]              # mm, phantom frame
//! ```
//!
//! `probe_from_face` is a row-major 4x4 rigid transform (checked: its rotation must be orthonormal to 1e-6, as
//! `lusar_geometry::transform::from_row_major` requires). Unknown keys are errors. Written files use Rust's
//! shortest round-trip float form, so a model reads back to the same numbers (the pose's
//! rotation to rounding: it is stored as a quaternion). Errors name the file and, for syntax
//! errors, the line; the model is then checked ([`ProbeMarker::validate`], [`PhantomFiducials::validate`]), and a
//! model that fails is a [`ModelsError::InvalidFile`] whose cause is the validation's [`ModelsError::InvalidModel`].

use std::path::Path;

use lusar_geometry::transform::{from_row_major, to_row_major};
use nalgebra::Point3;
use serde::Deserialize;

use crate::error::{ModelsError, Result};
use crate::fiducials::{Fiducial, PhantomFiducials};
use crate::marker::{FaceColour, MarkerFace, ProbeMarker};

/// Largest marker file read (bytes): a marker has a few faces; anything larger is not a marker file.
pub(crate) const MAX_MARKER_TOML_BYTES: u64 = 1 << 20;
/// The `kind` of a probe-marker file.
pub(crate) const PROBE_MARKER_KIND: &str = "probe-marker";
/// The `kind` of a phantom-fiducials file.
pub(crate) const PHANTOM_FIDUCIALS_KIND: &str = "phantom-fiducials";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFace {
    name: String,
    squares: [u32; 2],
    square_mm: f64,
    first_square: Option<FaceColour>,
    id_offset: Option<u32>,
    probe_from_face: [[f64; 4]; 4],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFiducial {
    name: String,
    position: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModel {
    kind: String,
    name: Option<String>,
    #[serde(default)]
    face: Vec<FileFace>,
    diameter_mm: Option<f64>,
    #[serde(default)]
    fiducial: Vec<FileFiducial>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

fn config_error(source: &Path, line: Option<usize>, message: impl Into<String>) -> ModelsError {
    ModelsError::Config {
        path: source.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn invalid_file(source: &Path, e: ModelsError) -> ModelsError {
    ModelsError::InvalidFile {
        path: source.to_path_buf(),
        source: Box::new(e),
    }
}

fn parse_file(text: &str, source: &Path, kind: &str) -> Result<FileModel> {
    let file: FileModel = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        config_error(source, line, e.message().trim_end())
    })?;
    if file.kind != kind {
        return Err(config_error(
            source,
            None,
            format!("kind is `{}`, expected `{kind}`", file.kind),
        ));
    }
    Ok(file)
}

/// Parses probe-marker TOML text (`source` names it in errors) and validates the model.
pub fn parse_probe_marker(text: &str, source: &Path) -> Result<ProbeMarker> {
    let file = parse_file(text, source, PROBE_MARKER_KIND)?;
    if file.diameter_mm.is_some() || !file.fiducial.is_empty() {
        return Err(config_error(
            source,
            None,
            "a probe-marker file has no diameter_mm or [[fiducial]]",
        ));
    }
    let faces = file
        .face
        .iter()
        .map(|f| {
            let probe_from_face =
                from_row_major(&f.probe_from_face).map_err(|e| ModelsError::FacePose {
                    path: source.to_path_buf(),
                    face: f.name.clone(),
                    source: e,
                })?;
            Ok(MarkerFace {
                name: f.name.clone(),
                squares_long: f.squares[0],
                squares_short: f.squares[1],
                square_mm: f.square_mm,
                first_square: f.first_square.unwrap_or(FaceColour::Dark),
                id_offset: f.id_offset.unwrap_or(0),
                probe_from_face,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let marker = ProbeMarker {
        name: file.name.unwrap_or_else(|| source.display().to_string()),
        faces,
    };
    marker.validate().map_err(|e| invalid_file(source, e))?;
    Ok(marker)
}

/// Parses phantom-fiducials TOML text and validates the set.
pub fn parse_phantom_fiducials(text: &str, source: &Path) -> Result<PhantomFiducials> {
    let file = parse_file(text, source, PHANTOM_FIDUCIALS_KIND)?;
    if !file.face.is_empty() {
        return Err(config_error(
            source,
            None,
            "a phantom-fiducials file has no [[face]]",
        ));
    }
    let diameter_mm = file
        .diameter_mm
        .ok_or_else(|| config_error(source, None, "missing diameter_mm"))?;
    let set = PhantomFiducials {
        name: file.name.unwrap_or_else(|| source.display().to_string()),
        diameter_mm,
        fiducials: file
            .fiducial
            .iter()
            .map(|f| Fiducial {
                name: f.name.clone(),
                position: Point3::from(f.position),
            })
            .collect(),
    };
    set.validate().map_err(|e| invalid_file(source, e))?;
    Ok(set)
}

fn read_text(path: &Path) -> Result<String> {
    let io = |e: std::io::Error| ModelsError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_MARKER_TOML_BYTES {
        return Err(config_error(
            path,
            None,
            format!("{len} bytes is more than MAX_MARKER_TOML_BYTES ({MAX_MARKER_TOML_BYTES})"),
        ));
    }
    std::fs::read_to_string(path).map_err(io)
}

/// Reads a probe-marker TOML file.
pub fn read_probe_marker(path: impl AsRef<Path>) -> Result<ProbeMarker> {
    let path = path.as_ref();
    parse_probe_marker(&read_text(path)?, path)
}

/// Reads a phantom-fiducials TOML file.
pub fn read_phantom_fiducials(path: impl AsRef<Path>) -> Result<PhantomFiducials> {
    let path = path.as_ref();
    parse_phantom_fiducials(&read_text(path)?, path)
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// The probe marker as TOML (shortest round-trip floats).
pub fn probe_marker_to_toml(marker: &ProbeMarker) -> String {
    let mut out = format!(
        "kind = \"{PROBE_MARKER_KIND}\"\nname = {}\n",
        quote(&marker.name)
    );
    for f in &marker.faces {
        let rows = to_row_major(&f.probe_from_face);
        let rows: Vec<String> = rows
            .iter()
            .map(|r| format!("[{:?}, {:?}, {:?}, {:?}]", r[0], r[1], r[2], r[3]))
            .collect();
        let colour = match f.first_square {
            FaceColour::Dark => "dark",
            FaceColour::Light => "light",
        };
        out.push_str(&format!(
            "\n[[face]]\nname = {}\nsquares = [{}, {}]\nsquare_mm = {:?}\nfirst_square = \"{colour}\"\n\
             id_offset = {}\nprobe_from_face = [{}]\n",
            quote(&f.name),
            f.squares_long,
            f.squares_short,
            f.square_mm,
            f.id_offset,
            rows.join(", ")
        ));
    }
    out
}

/// The fiducial set as TOML (shortest round-trip floats).
pub fn phantom_fiducials_to_toml(set: &PhantomFiducials) -> String {
    let mut out = format!(
        "kind = \"{PHANTOM_FIDUCIALS_KIND}\"\nname = {}\ndiameter_mm = {:?}\n",
        quote(&set.name),
        set.diameter_mm
    );
    for f in &set.fiducials {
        let p = f.position;
        out.push_str(&format!(
            "\n[[fiducial]]\nname = {}\nposition = [{:?}, {:?}, {:?}]\n",
            quote(&f.name),
            p.x,
            p.y,
            p.z
        ));
    }
    out
}

/// Writes text to `path` atomically (`lusar_io::write_atomic`); an existing file is replaced only if `overwrite`.
fn write_text_atomic(path: &Path, text: &str, overwrite: bool) -> Result<()> {
    lusar_io::write_atomic(path, text.as_bytes(), overwrite).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => ModelsError::Exists { path },
        lusar_io::WriteError::Io { path, source } => ModelsError::Io { path, source },
        lusar_io::WriteError::NotAFile { path } => ModelsError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
        },
    })
}

/// Writes a probe marker TOML file (atomic; `overwrite` to replace an existing file).
pub fn write_probe_marker(
    path: impl AsRef<Path>,
    marker: &ProbeMarker,
    overwrite: bool,
) -> Result<()> {
    write_text_atomic(path.as_ref(), &probe_marker_to_toml(marker), overwrite)
}

/// Writes a phantom-fiducials TOML file (atomic; `overwrite` to replace an existing file).
pub fn write_phantom_fiducials(
    path: impl AsRef<Path>,
    set: &PhantomFiducials,
    overwrite: bool,
) -> Result<()> {
    write_text_atomic(path.as_ref(), &phantom_fiducials_to_toml(set), overwrite)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mem() -> &'static Path {
        Path::new("<memory>")
    }

    /// Equal up to the rounding of the quaternion -> matrix -> quaternion trip of `probe_from_face`.
    fn assert_same_marker(a: &ProbeMarker, b: &ProbeMarker) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.faces.len(), b.faces.len());
        for (f, g) in a.faces.iter().zip(&b.faces) {
            let (fm, gm) = (
                to_row_major(&f.probe_from_face),
                to_row_major(&g.probe_from_face),
            );
            for (x, y) in fm.iter().flatten().zip(gm.iter().flatten()) {
                assert!((x - y).abs() <= 1e-15, "{x} vs {y}");
            }
            let (mut f2, mut g2) = (f.clone(), g.clone());
            f2.probe_from_face = nalgebra::Isometry3::identity();
            g2.probe_from_face = nalgebra::Isometry3::identity();
            assert_eq!(f2, g2);
        }
    }

    #[test]
    fn probe_marker_round_trips() {
        let m = ProbeMarker::paper();
        let text = probe_marker_to_toml(&m);
        let back = parse_probe_marker(&text, mem()).unwrap();
        assert_same_marker(&back, &m);
    }

    #[test]
    fn fiducials_round_trip_exactly() {
        let f = PhantomFiducials::paper();
        let back = parse_phantom_fiducials(&phantom_fiducials_to_toml(&f), mem()).unwrap();
        assert_eq!(back, f);
    }

    /// The whole one-line message (the error and its causes), as the CLI prints it.
    fn message(e: ModelsError) -> String {
        crate::error::message_chain(&e)
    }

    #[test]
    fn errors_name_the_line_and_the_problem() {
        let text = probe_marker_to_toml(&ProbeMarker::paper())
            .replace("square_mm = 3.175", "square_mm = \"x\"");
        let e = message(parse_probe_marker(&text, Path::new("m.toml")).unwrap_err());
        assert!(e.starts_with("m.toml:7:"), "{e}");

        // An inconsistent model: the file is named and the validation's refusal is kept as the cause.
        let text =
            probe_marker_to_toml(&ProbeMarker::paper()).replace("id_offset = 100", "id_offset = 5");
        let e = parse_probe_marker(&text, Path::new("m.toml")).unwrap_err();
        match &e {
            ModelsError::InvalidFile { path, source } => {
                assert_eq!(path, Path::new("m.toml"));
                assert!(
                    matches!(**source, ModelsError::InvalidModel { .. }),
                    "{source:?}"
                );
            }
            other => panic!("expected InvalidFile, got {other:?}"),
        }
        let e = message(e);
        assert!(
            e.starts_with("m.toml: invalid model") && e.contains("share ids"),
            "{e}"
        );

        let text = phantom_fiducials_to_toml(&PhantomFiducials::paper());
        let e = message(parse_probe_marker(&text, Path::new("f.toml")).unwrap_err());
        assert!(e.contains("expected `probe-marker`"), "{e}");

        let sheared = "kind = \"probe-marker\"\n[[face]]\nname = \"a\"\nsquares = [6, 2]\nsquare_mm = 3.0\n\
                       probe_from_face = [[1.5, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], \
                       [0.0, 0.0, 0.0, 1.0]]\n";
        let e = parse_probe_marker(sheared, Path::new("m.toml")).unwrap_err();
        assert!(
            matches!(&e, ModelsError::FacePose { face, .. } if face == "a"),
            "{e:?}"
        );
        let e = message(e);
        assert!(e.starts_with("m.toml: face `a`: probe_from_face: "), "{e}");

        let e =
            message(parse_probe_marker("kind = \"probe-marker\"\nbogus = 1\n", mem()).unwrap_err());
        assert!(e.contains("bogus"), "{e}");

        let e = message(
            parse_phantom_fiducials(
                &phantom_fiducials_to_toml(&PhantomFiducials::paper())
                    .replace("diameter_mm = 6.0\n", ""),
                Path::new("f.toml"),
            )
            .unwrap_err(),
        );
        assert_eq!(e, "f.toml: missing diameter_mm");
    }

    #[test]
    fn a_missing_file_names_itself_and_keeps_the_os_error() {
        let dir = lusar_testdata::scratch("models-missing");
        let path = dir.join("absent.toml");
        let e = read_probe_marker(&path).unwrap_err();
        assert!(
            matches!(&e, ModelsError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
        );
        let m = message(e);
        // The path once, then the operating system's message once (not repeated by the chain).
        assert!(m.starts_with(&format!("{}: ", path.display())), "{m}");
        assert_eq!(m.matches(&path.display().to_string()).count(), 1, "{m}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writing_is_atomic_and_does_not_overwrite() {
        let dir = lusar_testdata::scratch("models-toml");
        let path = dir.join("probe.toml");
        write_probe_marker(&path, &ProbeMarker::paper(), false).unwrap();
        assert!(matches!(
            write_probe_marker(&path, &ProbeMarker::paper(), false),
            Err(ModelsError::Exists { .. })
        ));
        write_probe_marker(&path, &ProbeMarker::paper(), true).unwrap();
        assert_same_marker(&read_probe_marker(&path).unwrap(), &ProbeMarker::paper());
        let fiducials = dir.join("fiducials.toml");
        write_phantom_fiducials(&fiducials, &PhantomFiducials::paper(), false).unwrap();
        assert_eq!(
            read_phantom_fiducials(&fiducials).unwrap(),
            PhantomFiducials::paper()
        );
        // Nothing but the two files is left behind (no temporary file).
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
