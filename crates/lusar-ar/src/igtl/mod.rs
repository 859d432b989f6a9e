//! The OpenIGTLink protocol: [`header`] (the 58-byte header), [`crc`] (CRC-64 ECMA-182 of the body),
//! [`message`] (TRANSFORM, IMAGE, STATUS, GET_/STT_/STP_/RTS_ contents), [`codec`] (framing, v3 extended header and
//! metadata, caps, typed errors).

pub mod codec;
pub mod crc;
pub mod header;
pub mod message;

pub use codec::{CodecError, Limits, Message, read_message};
pub use header::{HEADER_VERSION_1, HEADER_VERSION_2, Header, Timestamp};
pub use message::{Content, Image, ScalarType, Status, Transform};
