//! Small helpers over `roxmltree` for PLUS XML: reading a bounded document, and typed attributes whose errors name
//! the file and line.

use std::path::Path;

use roxmltree::{Document, Node};

use crate::error::{Location, Result, UltrasoundError, io_error};
use crate::homogeneous::HomogeneousMatrix;

/// Largest XML file read (bytes). PLUS device sets are a few kB; the fCal calibration results are 1 MB; 64 MiB
/// leaves room for long result files while refusing to load something that is not a PLUS XML file.
pub(crate) const MAX_XML_BYTES: u64 = 64 * 1024 * 1024;

/// Reads a text file of at most [`MAX_XML_BYTES`].
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| io_error(path, e))?
        .len();
    if len > MAX_XML_BYTES {
        return Err(UltrasoundError::Config {
            at: Location::file(path),
            source: None,
            message: format!("{len} bytes is more than MAX_XML_BYTES ({MAX_XML_BYTES})"),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    String::from_utf8(bytes).map_err(|_| UltrasoundError::Config {
        at: Location::file(path),
        source: None,
        message: "not UTF-8 text".to_string(),
    })
}

/// Parses XML text, turning a syntax error into a [`UltrasoundError::Config`] with its line.
pub(crate) fn parse<'t>(text: &'t str, path: &Path) -> Result<Document<'t>> {
    Document::parse(text).map_err(|e| UltrasoundError::Config {
        at: Location::line(path, e.pos().row as usize),
        message: "not well-formed XML".to_string(),
        source: Some(Box::new(e)),
    })
}

/// A document with the file it came from, for error messages.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Xml<'a, 'input> {
    pub doc: &'a Document<'input>,
    pub path: &'a Path,
}

impl<'a, 'input> Xml<'a, 'input> {
    /// The 1-based line where `node` starts.
    pub fn line(&self, node: Node<'_, '_>) -> usize {
        self.doc.text_pos_at(node.range().start).row as usize
    }

    /// A config error at `node`.
    pub fn error(&self, node: Node<'_, '_>, message: String) -> UltrasoundError {
        UltrasoundError::Config {
            at: Location::line(self.path, self.line(node)),
            source: None,
            message,
        }
    }

    /// The element children of `node` named `name`.
    pub fn children<'n>(
        node: Node<'n, 'input>,
        name: &'n str,
    ) -> impl Iterator<Item = Node<'n, 'input>> + 'n {
        node.children()
            .filter(move |c| c.is_element() && c.tag_name().name() == name)
    }

    /// The first element child of `node` named `name`.
    pub fn child<'n>(node: Node<'n, 'input>, name: &'n str) -> Option<Node<'n, 'input>> {
        Self::children(node, name).next()
    }

    /// A required attribute.
    pub fn required<'n>(&self, node: Node<'n, 'input>, name: &str) -> Result<&'n str> {
        node.attribute(name).ok_or_else(|| {
            self.error(
                node,
                format!("<{}> has no {name} attribute", node.tag_name().name()),
            )
        })
    }

    /// An optional number.
    pub fn number(&self, node: Node<'_, '_>, name: &str) -> Result<Option<f64>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.error(node, format!("{name}=\"{text}\" is not a finite number"))),
        }
    }

    /// An optional list of exactly `N` finite numbers.
    pub fn numbers<const N: usize>(
        &self,
        node: Node<'_, '_>,
        name: &str,
    ) -> Result<Option<[f64; N]>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        let bad = || self.error(node, format!("{name}=\"{text}\" is not {N} finite numbers"));
        let values: Vec<f64> = text
            .split_whitespace()
            .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        <[f64; N]>::try_from(values).map(Some).map_err(|_| bad())
    }

    /// An optional non-negative integer.
    pub fn integer(&self, node: Node<'_, '_>, name: &str) -> Result<Option<u32>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        text.trim().parse::<u32>().map(Some).map_err(|_| {
            self.error(
                node,
                format!("{name}=\"{text}\" is not a non-negative integer"),
            )
        })
    }

    /// An optional list of exactly two non-negative integers (a pixel position or size).
    pub fn integer_pair(&self, node: Node<'_, '_>, name: &str) -> Result<Option<[u32; 2]>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        let bad = || {
            self.error(
                node,
                format!("{name}=\"{text}\" is not two non-negative integers"),
            )
        };
        let values: Vec<u32> = text
            .split_whitespace()
            .map(|t| t.parse::<u32>().ok())
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        <[u32; 2]>::try_from(values).map(Some).map_err(|_| bad())
    }

    /// An optional `TRUE`/`FALSE` (any case).
    pub fn boolean(&self, node: Node<'_, '_>, name: &str) -> Result<Option<bool>> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        if text.trim().eq_ignore_ascii_case("true") {
            Ok(Some(true))
        } else if text.trim().eq_ignore_ascii_case("false") {
            Ok(Some(false))
        } else {
            Err(self.error(node, format!("{name}=\"{text}\" is neither TRUE nor FALSE")))
        }
    }

    /// A required 4x4 row-major matrix attribute (16 numbers, any whitespace).
    pub fn matrix(&self, node: Node<'_, '_>, name: &str) -> Result<HomogeneousMatrix> {
        let text = self.required(node, name)?;
        HomogeneousMatrix::parse(text)
            .map_err(|m| self.error(node, format!("{name}: malformed matrix: {m}")))
    }
}
