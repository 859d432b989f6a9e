//! The 58-byte OpenIGTLink header that starts every message.
//!
//! Layout (spec, "Header", <http://openigtlink.org/protocols/v2_header.html>; all numbers big-endian):
//!
//! | offset | bytes | field | |
//! |---|---|---|---|
//! | 0 | 2 | `VERSION` | header version: 1 for protocol versions 1 and 2, 2 for protocol version 3 |
//! | 2 | 12 | `TYPE` | message type name, ASCII, NUL-padded (`TRANSFORM`, `IMAGE`, `GET_IMAGE`, ...) |
//! | 14 | 20 | `DEVICE_NAME` | ASCII, NUL-padded (may be empty) |
//! | 34 | 8 | `TIME_STAMP` | 32.32 fixed point: seconds since 1970-01-01 UTC, then the fraction times 2^32 |
//! | 42 | 8 | `BODY_SIZE` | bytes of the body that follows |
//! | 50 | 8 | `CRC` | CRC-64 ECMA-182 of the body ([`super::crc`]) |
//!
//! Protocol version 3 (header version 2, spec `Documents/Protocol/header.md` of the OpenIGTLink repository, "Version 3")
//! keeps this header and puts an extended header, the content, a metadata header and the metadata in the body
//! ([`super::codec`]).

use super::codec::CodecError;

/// Bytes of the header.
pub const HEADER_SIZE: usize = 58;
/// Bytes of the `TYPE` field.
pub const TYPE_SIZE: usize = 12;
/// Bytes of the `DEVICE_NAME` field.
pub const DEVICE_NAME_SIZE: usize = 20;
/// Header version of protocol versions 1 and 2 (no extended header).
pub const HEADER_VERSION_1: u16 = 1;
/// Header version of protocol version 3 (extended header and metadata in the body).
pub const HEADER_VERSION_2: u16 = 2;

/// A 32.32 fixed-point time stamp (spec, "Header", `TIME_STAMP`): seconds since the UNIX epoch in the upper 32
/// bits, the fraction of a second times 2^32 in the lower 32.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timestamp(pub u64);

impl Timestamp {
    /// From seconds since the epoch (negative, non-finite or too large values clamp to the representable range).
    pub fn from_secs_f64(secs: f64) -> Self {
        if !(secs > 0.0) {
            return Self(0);
        }
        let max = f64::from(u32::MAX);
        if secs >= max + 1.0 {
            return Self(u64::MAX);
        }
        let whole = secs.floor();
        let frac = ((secs - whole) * 4_294_967_296.0)
            .round()
            .min(f64::from(u32::MAX));
        Self(((whole as u64) << 32) | frac as u64)
    }

    /// The current wall-clock time.
    pub fn now() -> Self {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| Self::from_secs_f64(d.as_secs_f64()))
            .unwrap_or_default()
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(self) -> f64 {
        (self.0 >> 32) as f64 + (self.0 & 0xFFFF_FFFF) as f64 / 4_294_967_296.0
    }
}

/// A decoded header.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    /// Header version ([`HEADER_VERSION_1`] or [`HEADER_VERSION_2`]).
    pub version: u16,
    /// Message type name (at most [`TYPE_SIZE`] ASCII characters, not empty).
    pub type_name: String,
    /// Device name (at most [`DEVICE_NAME_SIZE`] ASCII characters).
    pub device_name: String,
    /// Time stamp.
    pub timestamp: Timestamp,
    /// Bytes of the body.
    pub body_size: u64,
    /// CRC-64 of the body, as sent.
    pub crc: u64,
}

/// Checks a name for a fixed-size field: printable ASCII, at most `size` bytes, and not empty where `field` is the
/// type.
pub(crate) fn check_name(name: &str, size: usize, field: &'static str) -> Result<(), CodecError> {
    let printable = name.bytes().all(|b| (0x20..0x7F).contains(&b));
    if !printable || name.len() > size || (field == "type" && name.is_empty()) {
        return Err(CodecError::BadName {
            field,
            name: name.escape_default().to_string(),
        });
    }
    Ok(())
}

/// Reads a NUL-padded ASCII field: the bytes up to the first NUL must be printable ASCII.
fn read_name(bytes: &[u8], field: &'static str) -> Result<String, CodecError> {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    let text = &bytes[..end];
    if !text.iter().all(|b| (0x20..0x7F).contains(b)) || (field == "type" && text.is_empty()) {
        return Err(CodecError::BadName {
            field,
            name: String::from_utf8_lossy(text).escape_default().to_string(),
        });
    }
    Ok(text.iter().map(|&b| char::from(b)).collect())
}

fn be_u64(bytes: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&bytes[..8]);
    u64::from_be_bytes(a)
}

impl Header {
    /// Decodes a header; refuses an unknown version and type or device names that are not printable ASCII (so that
    /// a stream of garbage is refused at its first header, before its body size is believed).
    pub fn decode(bytes: &[u8; HEADER_SIZE]) -> Result<Self, CodecError> {
        let version = u16::from_be_bytes([bytes[0], bytes[1]]);
        if version != HEADER_VERSION_1 && version != HEADER_VERSION_2 {
            return Err(CodecError::UnsupportedVersion(version));
        }
        let type_name = read_name(&bytes[2..2 + TYPE_SIZE], "type")?;
        let device_name = read_name(&bytes[14..14 + DEVICE_NAME_SIZE], "device name")?;
        Ok(Self {
            version,
            type_name,
            device_name,
            timestamp: Timestamp(be_u64(&bytes[34..42])),
            body_size: be_u64(&bytes[42..50]),
            crc: be_u64(&bytes[50..58]),
        })
    }

    /// Encodes the header (names are checked).
    pub fn encode(&self) -> Result<[u8; HEADER_SIZE], CodecError> {
        check_name(&self.type_name, TYPE_SIZE, "type")?;
        check_name(&self.device_name, DEVICE_NAME_SIZE, "device name")?;
        let mut out = [0u8; HEADER_SIZE];
        out[0..2].copy_from_slice(&self.version.to_be_bytes());
        out[2..2 + self.type_name.len()].copy_from_slice(self.type_name.as_bytes());
        out[14..14 + self.device_name.len()].copy_from_slice(self.device_name.as_bytes());
        out[34..42].copy_from_slice(&self.timestamp.0.to_be_bytes());
        out[42..50].copy_from_slice(&self.body_size.to_be_bytes());
        out[50..58].copy_from_slice(&self.crc.to_be_bytes());
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trip_and_layout() {
        let h = Header {
            version: 1,
            type_name: "TRANSFORM".into(),
            device_name: "ProbeToReference".into(),
            timestamp: Timestamp::from_secs_f64(1_700_000_000.25),
            body_size: 48,
            crc: 0x0123_4567_89AB_CDEF,
        };
        let bytes = h.encode().unwrap();
        assert_eq!(&bytes[0..2], &[0, 1]);
        assert_eq!(&bytes[2..11], b"TRANSFORM");
        assert_eq!(bytes[11], 0);
        // 0.25 s is 2^30 in the fraction.
        assert_eq!(&bytes[38..42], &0x4000_0000u32.to_be_bytes());
        assert_eq!(&bytes[42..50], &48u64.to_be_bytes());
        assert_eq!(Header::decode(&bytes).unwrap(), h);
        assert!((h.timestamp.as_secs_f64() - 1_700_000_000.25).abs() < 1e-6);
    }

    #[test]
    fn bad_headers_are_typed_errors() {
        let mut bytes = [0u8; HEADER_SIZE];
        assert!(matches!(
            Header::decode(&bytes),
            Err(CodecError::UnsupportedVersion(0))
        ));
        bytes[1] = 1;
        assert!(matches!(
            Header::decode(&bytes),
            Err(CodecError::BadName { field: "type", .. })
        ));
        bytes[2] = 0xFF;
        assert!(matches!(
            Header::decode(&bytes),
            Err(CodecError::BadName { .. })
        ));
        let long = Header {
            version: 1,
            type_name: "A_TYPE_TOO_LONG".into(),
            device_name: String::new(),
            timestamp: Timestamp(0),
            body_size: 0,
            crc: 0,
        };
        assert!(long.encode().is_err());
        assert_eq!(Timestamp::from_secs_f64(-1.0), Timestamp(0));
        assert_eq!(Timestamp::from_secs_f64(f64::NAN), Timestamp(0));
    }
}
