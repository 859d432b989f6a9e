//! The project's TOML format for an N-wire phantom: the same content as PLUS's `PhantomDefinition`, easier to write.
//!
//! # Format
//! ```toml
//! name = "fCal 1.2, 3 N-wires"          # optional
//!
//! [[pattern]]                           # one per N, in order; wires 1 and 3 parallel, wire 2 the diagonal
//! wires = [
//!   { name = "1:E2_e2", front = [20.0, 0.0, 10.0], back = [20.0, 40.0, 10.0] },
//!   { name = "2:I2_f2", front = [40.0, 0.0, 10.0], back = [25.0, 40.0, 10.0] },
//!   { name = "3:J2_j2", front = [45.0, 0.0, 10.0], back = [45.0, 40.0, 10.0] },
//! ]
//!
//! [[landmark]]                          # optional
//! name = "#1"
//! position = [95.0, 5.0, 15.0]
//! ```
//!
//! Coordinates are in millimetres in the phantom frame. The file is checked with PLUS's N-wire rules
//! ([`super::phantom::check_n_wire`]); errors name the file and, for syntax errors, the line.

use std::path::Path;

use nalgebra::Point3;
use serde::Deserialize;

use super::phantom::{Landmark, NWirePattern, PhantomDefinition, PhantomDescription, Wire};
use crate::error::{Location, Result, UltrasoundError};

/// Largest phantom file read (bytes): a phantom has tens of wires; anything larger is not a phantom file.
pub(crate) const MAX_PHANTOM_TOML_BYTES: u64 = 1 << 20;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileWire {
    name: String,
    front: [f64; 3],
    back: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePattern {
    wires: Vec<FileWire>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileLandmark {
    name: String,
    position: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePhantom {
    name: Option<String>,
    #[serde(default)]
    pattern: Vec<FilePattern>,
    #[serde(default)]
    landmark: Vec<FileLandmark>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

/// Parses phantom TOML text; `source` names it in errors.
pub fn parse_phantom_toml(text: &str, source: &Path) -> Result<PhantomDefinition> {
    let file: FilePhantom = toml::from_str(text).map_err(|e| {
        let at = match e.span() {
            Some(span) => Location::line(source, line_of(text, span.start)),
            None => Location::file(source),
        };
        UltrasoundError::Config {
            at,
            source: None,
            message: e.message().to_string(),
        }
    })?;
    if file.pattern.is_empty() {
        return Err(UltrasoundError::Config {
            at: Location::file(source),
            source: None,
            message: "no [[pattern]]".into(),
        });
    }
    let finite = |v: &[f64; 3], what: &str| -> Result<Point3<f64>> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(Point3::from(*v))
        } else {
            Err(UltrasoundError::Config {
                at: Location::file(source),
                source: None,
                message: format!("{what}: non-finite coordinate"),
            })
        }
    };
    let mut patterns = Vec::with_capacity(file.pattern.len());
    for (i, p) in file.pattern.iter().enumerate() {
        let wires: Vec<Wire> = p
            .wires
            .iter()
            .map(|w| {
                Ok(Wire {
                    id: None,
                    name: w.name.clone(),
                    front: finite(&w.front, &format!("pattern {i}, wire {}", w.name))?,
                    back: finite(&w.back, &format!("pattern {i}, wire {}", w.name))?,
                })
            })
            .collect::<Result<_>>()?;
        super::phantom::check_n_wire(&wires).map_err(|message| {
            UltrasoundError::InvalidPhantom {
                at: Location::file(source),
                pattern: i,
                message,
            }
        })?;
        let [a, b, c]: [Wire; 3] =
            wires
                .try_into()
                .map_err(|_| UltrasoundError::InvalidPhantom {
                    at: Location::file(source),
                    pattern: i,
                    message: "an N-wire pattern has 3 wires".into(),
                })?;
        patterns.push(NWirePattern { wires: [a, b, c] });
    }
    let landmarks = file
        .landmark
        .iter()
        .map(|l| {
            Ok(Landmark {
                name: l.name.clone(),
                position: finite(&l.position, &format!("landmark {}", l.name))?,
            })
        })
        .collect::<Result<_>>()?;
    Ok(PhantomDefinition {
        description: PhantomDescription {
            name: file.name,
            ..PhantomDescription::default()
        },
        patterns,
        landmarks,
    })
}

/// Reads a phantom TOML file.
pub fn read_phantom_toml(path: impl AsRef<Path>) -> Result<PhantomDefinition> {
    let path = path.as_ref();
    let io = |e: std::io::Error| UltrasoundError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_PHANTOM_TOML_BYTES {
        return Err(UltrasoundError::Config {
            at: Location::file(path),
            source: None,
            message: format!(
                "{len} bytes is more than MAX_PHANTOM_TOML_BYTES ({MAX_PHANTOM_TOML_BYTES})"
            ),
        });
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    parse_phantom_toml(&text, path)
}

/// Writes a phantom as TOML (numbers in shortest round-trip form, so it reads back to the same bits).
pub fn phantom_to_toml(phantom: &PhantomDefinition) -> String {
    let quote = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
    let point = |p: &Point3<f64>| format!("[{:?}, {:?}, {:?}]", p.x, p.y, p.z);
    let mut out = String::new();
    if let Some(name) = &phantom.description.name {
        out.push_str(&format!("name = {}\n", quote(name)));
    }
    for p in &phantom.patterns {
        out.push_str("\n[[pattern]]\nwires = [\n");
        for w in &p.wires {
            out.push_str(&format!(
                "  {{ name = {}, front = {}, back = {} }},\n",
                quote(&w.name),
                point(&w.front),
                point(&w.back)
            ));
        }
        out.push_str("]\n");
    }
    for l in &phantom.landmarks {
        out.push_str(&format!(
            "\n[[landmark]]\nname = {}\nposition = {}\n",
            quote(&l.name),
            point(&l.position)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const FCAL_FIRST_N: &str = r##"
name = "test"
[[pattern]]
wires = [
  { name = "1:E2_e2", front = [20.0, 0.0, 10.0], back = [20.0, 40.0, 10.0] },
  { name = "2:I2_f2", front = [40.0, 0.0, 10.0], back = [25.0, 40.0, 10.0] },
  { name = "3:J2_j2", front = [45.0, 0.0, 10.0], back = [45.0, 40.0, 10.0] },
]
[[landmark]]
name = "#1"
position = [95.0, 5.0, 15.0]
"##;

    #[test]
    fn parses_and_round_trips() {
        let p = parse_phantom_toml(FCAL_FIRST_N, Path::new("p.toml")).unwrap();
        assert_eq!(p.patterns.len(), 1);
        assert_eq!(p.patterns[0].wires[1].back, Point3::new(25.0, 40.0, 10.0));
        assert_eq!(p.landmarks[0].name, "#1");
        let again = parse_phantom_toml(&phantom_to_toml(&p), Path::new("q.toml")).unwrap();
        assert_eq!(again, p);
    }

    #[test]
    fn bad_files_name_the_problem() {
        let e = parse_phantom_toml("[[pattern]]\nwires = [1, 2]\n", Path::new("bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.toml:2"), "{e}");
        let two = FCAL_FIRST_N.replace(
            "  { name = \"3:J2_j2\", front = [45.0, 0.0, 10.0], back = [45.0, 40.0, 10.0] },\n",
            "",
        );
        let e = parse_phantom_toml(&two, Path::new("two.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 wires"), "{e}");
        let skew = FCAL_FIRST_N.replace("back = [45.0, 40.0, 10.0]", "back = [47.0, 40.0, 10.0]");
        let e = parse_phantom_toml(&skew, Path::new("skew.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("parallel"), "{e}");
        let e = parse_phantom_toml("colour = 3\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml"), "{e}");
    }
}
