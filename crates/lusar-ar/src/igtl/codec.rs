//! Framing: a message is its 58-byte header ([`super::header`]) and `BODY_SIZE` bytes of body whose CRC-64 the
//! header carries.
//!
//! Header version 1 (protocol versions 1 and 2): the body is the content. Header version 2 (protocol version 3,
//! OpenIGTLink repository `Documents/Protocol/header.md`, "Extended Header" and "Metadata"): the body is
//!
//! 1. the extended header, 12 bytes: `EXT_HEADER_SIZE` u16 (12), `METADATA_HEADER_SIZE` u16, `METADATA_SIZE` u32,
//!    `MESSAGE_ID` u32;
//! 2. the content;
//! 3. the metadata header: `INDEX_COUNT` u16, then per entry `KEY_SIZE` u16, `VALUE_ENCODING` u16 (an IANA
//!    character-set number: 3 US-ASCII, 106 UTF-8), `VALUE_SIZE` u32, so `2 + 8 * INDEX_COUNT` bytes;
//! 4. the metadata: each key then its value, in entry order.
//!
//! The CRC covers the whole body. Reading never believes a size before checking it against [`Limits`] and the bytes
//! that are there, and never panics on garbage: every failure is a [`CodecError`].

use std::io::Read;

use thiserror::Error;

use super::crc::crc64;
use super::header::{
    DEVICE_NAME_SIZE, HEADER_SIZE, HEADER_VERSION_1, HEADER_VERSION_2, Header, Timestamp,
    check_name,
};
use super::message::Content;

/// Bytes of the v3 extended header.
pub const EXTENDED_HEADER_SIZE: usize = 12;
/// IANA character set number of US-ASCII (metadata value encoding).
pub const ENCODING_US_ASCII: u16 = 3;
/// IANA character set number of UTF-8.
pub const ENCODING_UTF8: u16 = 106;
/// Default cap on a body lusar accepts: a 16-bit 1024 x 1024 x 4-component image with room to spare. A server
/// only ever receives small queries, so it sets a far smaller cap ([`crate::server::ServerConfig`]).
pub const DEFAULT_MAX_BODY_BYTES: u64 = 16 << 20;

/// A failure to read or write a message.
#[derive(Debug, Error)]
pub enum CodecError {
    /// The peer closed the connection between messages.
    #[error("connection closed")]
    Closed,
    /// The stream ended inside a message.
    #[error("truncated message: the stream ended after {got} of {needed} bytes of the {part}")]
    Truncated {
        /// Header or body.
        part: &'static str,
        /// Bytes expected.
        needed: u64,
        /// Bytes read.
        got: u64,
    },
    /// Any other I/O failure.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
    /// A header version other than 1 and 2.
    #[error("unsupported header version {0} (OpenIGTLink header versions are 1 and 2)")]
    UnsupportedVersion(u16),
    /// A type, device or error name that is not printable ASCII of the field's size (or an empty type).
    #[error("bad {field} {name:?}: printable ASCII of at most the field's size expected")]
    BadName {
        /// Which field.
        field: &'static str,
        /// The name, escaped.
        name: String,
    },
    /// A body larger than the cap.
    #[error("body of {size} bytes exceeds the cap of {max} bytes")]
    TooLarge {
        /// BODY_SIZE.
        size: u64,
        /// The cap.
        max: u64,
    },
    /// The body's CRC is not the header's. The whole message was read: the stream is still in step.
    #[error("CRC mismatch: header {expected:#018x}, body {computed:#018x}")]
    CrcMismatch {
        /// The header's CRC.
        expected: u64,
        /// The body's.
        computed: u64,
    },
    /// A v3 extended header or metadata that does not fit the body. The whole message was read.
    #[error("bad extended header or metadata: {0}")]
    BadExtended(String),
    /// A content that does not fit its type. The whole message was read.
    #[error("bad {type_name} content: {reason}")]
    BadContent {
        /// The type.
        type_name: String,
        /// What is wrong.
        reason: String,
    },
}

impl CodecError {
    /// Whether the stream is still in step after this error (the whole message was read, so the next header can
    /// be read): true for CRC, metadata and content errors, false for broken framing and I/O.
    pub fn stream_in_step(&self) -> bool {
        matches!(
            self,
            Self::CrcMismatch { .. } | Self::BadExtended(_) | Self::BadContent { .. }
        )
    }
}

/// Caps applied while reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest `BODY_SIZE` accepted (default [`DEFAULT_MAX_BODY_BYTES`]).
    pub max_body_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
        }
    }
}

/// A message: header fields, v3 metadata and content.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// Header version the message came with or is sent with ([`HEADER_VERSION_1`] or [`HEADER_VERSION_2`]).
    pub version: u16,
    /// Device name (at most 20 ASCII characters).
    pub device_name: String,
    /// Time stamp.
    pub timestamp: Timestamp,
    /// v3 message id (0 in version 1).
    pub message_id: u32,
    /// v3 metadata (key, value), in order; not sent in version 1.
    pub metadata: Vec<(String, String)>,
    /// The content.
    pub content: Content,
}

impl Message {
    /// A version-1 message without metadata.
    pub fn new(device_name: impl Into<String>, timestamp: Timestamp, content: Content) -> Self {
        Self {
            version: HEADER_VERSION_1,
            device_name: device_name.into(),
            timestamp,
            message_id: 0,
            metadata: Vec::new(),
            content,
        }
    }

    /// The bytes on the wire: header then body.
    pub fn encode(&self) -> Result<Vec<u8>, CodecError> {
        let type_name = self.content.type_name();
        check_name(&self.device_name, DEVICE_NAME_SIZE, "device name")?;
        let mut body = Vec::new();
        match self.version {
            HEADER_VERSION_1 => self.content.encode(&mut body)?,
            HEADER_VERSION_2 => {
                let mut meta_header = Vec::new();
                let mut meta = Vec::new();
                let count = u16::try_from(self.metadata.len()).map_err(|_| {
                    CodecError::BadExtended("more than 65535 metadata entries".into())
                })?;
                meta_header.extend_from_slice(&count.to_be_bytes());
                for (k, v) in &self.metadata {
                    let key_size = u16::try_from(k.len()).map_err(|_| {
                        CodecError::BadExtended(format!("metadata key of {} bytes", k.len()))
                    })?;
                    let value_size = u32::try_from(v.len()).map_err(|_| {
                        CodecError::BadExtended(format!("metadata value of {} bytes", v.len()))
                    })?;
                    let encoding = if v.is_ascii() {
                        ENCODING_US_ASCII
                    } else {
                        ENCODING_UTF8
                    };
                    meta_header.extend_from_slice(&key_size.to_be_bytes());
                    meta_header.extend_from_slice(&encoding.to_be_bytes());
                    meta_header.extend_from_slice(&value_size.to_be_bytes());
                    meta.extend_from_slice(k.as_bytes());
                    meta.extend_from_slice(v.as_bytes());
                }
                let too_big = |what: &str| CodecError::BadExtended(format!("{what} too large"));
                body.extend_from_slice(&(EXTENDED_HEADER_SIZE as u16).to_be_bytes());
                body.extend_from_slice(
                    &u16::try_from(meta_header.len())
                        .map_err(|_| too_big("metadata header"))?
                        .to_be_bytes(),
                );
                body.extend_from_slice(
                    &u32::try_from(meta.len())
                        .map_err(|_| too_big("metadata"))?
                        .to_be_bytes(),
                );
                body.extend_from_slice(&self.message_id.to_be_bytes());
                self.content.encode(&mut body)?;
                body.extend_from_slice(&meta_header);
                body.extend_from_slice(&meta);
            }
            v => return Err(CodecError::UnsupportedVersion(v)),
        }
        let header = Header {
            version: self.version,
            type_name,
            device_name: self.device_name.clone(),
            timestamp: self.timestamp,
            body_size: body.len() as u64,
            crc: crc64(&body),
        };
        let mut out = Vec::with_capacity(HEADER_SIZE + body.len());
        out.extend_from_slice(&header.encode()?);
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// Decodes a message from its header and body (the CRC is checked here).
    pub fn decode(header: &Header, body: &[u8]) -> Result<Self, CodecError> {
        let computed = crc64(body);
        if computed != header.crc {
            return Err(CodecError::CrcMismatch {
                expected: header.crc,
                computed,
            });
        }
        let (content, message_id, metadata) = match header.version {
            HEADER_VERSION_2 => split_extended(body)?,
            _ => (body, 0, Vec::new()),
        };
        Ok(Self {
            version: header.version,
            device_name: header.device_name.clone(),
            timestamp: header.timestamp,
            message_id,
            metadata,
            content: Content::decode(&header.type_name, content)?,
        })
    }
}

type Extended<'a> = (&'a [u8], u32, Vec<(String, String)>);

/// Splits a v3 body into content, message id and metadata.
fn split_extended(body: &[u8]) -> Result<Extended<'_>, CodecError> {
    let bad = |s: String| CodecError::BadExtended(s);
    if body.len() < EXTENDED_HEADER_SIZE {
        return Err(bad(format!(
            "body of {} bytes has no room for the {EXTENDED_HEADER_SIZE}-byte extended header",
            body.len()
        )));
    }
    let ext_size = usize::from(u16::from_be_bytes([body[0], body[1]]));
    let meta_header_size = usize::from(u16::from_be_bytes([body[2], body[3]]));
    let meta_size = u32::from_be_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let message_id = u32::from_be_bytes([body[8], body[9], body[10], body[11]]);
    let tail = meta_header_size.saturating_add(meta_size);
    if ext_size < EXTENDED_HEADER_SIZE || ext_size.saturating_add(tail) > body.len() {
        return Err(bad(format!(
            "extended header {ext_size} + metadata header {meta_header_size} + metadata {meta_size} bytes \
             do not fit a body of {}",
            body.len()
        )));
    }
    let content = &body[ext_size..body.len() - tail];
    let mut metadata = Vec::new();
    if meta_header_size > 0 {
        let mh = &body[body.len() - tail..body.len() - meta_size];
        let values = &body[body.len() - meta_size..];
        if mh.len() < 2 {
            return Err(bad("metadata header shorter than its count".into()));
        }
        let count = usize::from(u16::from_be_bytes([mh[0], mh[1]]));
        if mh.len() != 2 + 8 * count {
            return Err(bad(format!(
                "metadata header of {} bytes for {count} entries (2 + 8 each)",
                mh.len()
            )));
        }
        let mut at = 0usize;
        for e in mh[2..].chunks_exact(8) {
            let key_size = usize::from(u16::from_be_bytes([e[0], e[1]]));
            let value_size = u32::from_be_bytes([e[4], e[5], e[6], e[7]]) as usize;
            let end = at.saturating_add(key_size).saturating_add(value_size);
            if end > values.len() {
                return Err(bad(format!(
                    "metadata entries need {end} bytes, the metadata has {}",
                    values.len()
                )));
            }
            let key = String::from_utf8_lossy(&values[at..at + key_size]).into_owned();
            let value = String::from_utf8_lossy(&values[at + key_size..end]).into_owned();
            metadata.push((key, value));
            at = end;
        }
    }
    Ok((content, message_id, metadata))
}

/// Fills `buf` from `r`; returns how many bytes were read before the end of the stream.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> Result<usize, CodecError> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(CodecError::Io(e)),
        }
    }
    Ok(got)
}

/// Reads one header and its body, refusing a body over `limits.max_body_bytes` before reading it.
pub fn read_raw<R: Read>(r: &mut R, limits: &Limits) -> Result<(Header, Vec<u8>), CodecError> {
    let mut hb = [0u8; HEADER_SIZE];
    match read_full(r, &mut hb)? {
        0 => return Err(CodecError::Closed),
        n if n < HEADER_SIZE => {
            return Err(CodecError::Truncated {
                part: "header",
                needed: HEADER_SIZE as u64,
                got: n as u64,
            });
        }
        _ => {}
    }
    let header = Header::decode(&hb)?;
    if header.body_size > limits.max_body_bytes {
        return Err(CodecError::TooLarge {
            size: header.body_size,
            max: limits.max_body_bytes,
        });
    }
    // Bounded by the cap just checked, which is far below usize::MAX on any target lusar builds for.
    let size = usize::try_from(header.body_size).map_err(|_| CodecError::TooLarge {
        size: header.body_size,
        max: limits.max_body_bytes,
    })?;
    let mut body = vec![0u8; size];
    let got = read_full(r, &mut body)?;
    if got < size {
        return Err(CodecError::Truncated {
            part: "body",
            needed: header.body_size,
            got: got as u64,
        });
    }
    Ok((header, body))
}

/// Reads and decodes one message.
pub fn read_message<R: Read>(r: &mut R, limits: &Limits) -> Result<Message, CodecError> {
    let (header, body) = read_raw(r, limits)?;
    Message::decode(&header, &body)
}
