//! # lusar-ar
//!
//! Augmented reality for tracked laparoscopic ultrasound: the ultrasound image warped into the laparoscope's view
//! through the distorted camera model with the probe's axes and the projected 95 % error ([`overlay`]), and the
//! tracked frames streamed to 3D Slicer (OpenIGTLinkIF) or any OpenIGTLink peer.
//!
//! ## OpenIGTLink, as implemented here
//! The protocol (spec: <http://openigtlink.org/protocols/v2_index.html>, and for version 3 the OpenIGTLink
//! repository's `Documents/Protocol/*.md`):
//! - every message is a **58-byte header** and a body, every number **big-endian** ([`igtl::header`]): header
//!   version u16 (1 for protocol versions 1 and 2, 2 for protocol version 3), type name 12 bytes, device name 20
//!   bytes (ASCII, NUL-padded), time stamp u64 in **32.32 fixed point** (seconds since 1970, fraction times 2^32),
//!   body size u64, and the **CRC-64 (ECMA-182 polynomial) of the body** ([`igtl::crc`]);
//! - with header version 2 (protocol v3) the body is a 12-byte extended header, the content, a metadata header and
//!   the metadata ([`igtl::codec`]);
//! - **TRANSFORM**: 48 bytes, 12 `f32`: the 3x3 part's columns (`R11 R21 R31 R12 ...`) then the translation;
//! - **IMAGE**: a 72-byte image header (version, components, scalar type, endian of the pixels, coordinate system,
//!   size i/j/k, the 12-`f32` matrix of direction-times-spacing columns and the centre's position, subvolume offset
//!   and size), then the pixels ([`igtl::message::Image`]);
//! - **STATUS**, and the queries `GET_`, `STT_`, `STP_` and their reply `RTS_` ([`igtl::message`]).
//!
//! ## What lusar streams
//! Per frame, as PlusServer names them: TRANSFORM `ProbeToReference` (the reference is lusar's camera frame),
//! TRANSFORM `ImageToProbe`, IMAGE `Image` placed in the reference frame; millimetres ([`source`]). The server
//! ([`server`]) listens on loopback unless told otherwise, caps clients and message sizes, and gives each client a
//! bounded queue that drops its oldest frame. [`client`] is lusar's side of a connection.
//!
//! ## Conventions
//! - **Transforms** are `a_from_b`; on the wire they take PLUS's `BToA` names (`reference_from_probe` is
//!   `ProbeToReference`). Matrices are 4x4 homogeneous, mm.
//! - **Pixels:** (0, 0) is the centre of the top-left pixel; the IMAGE's centre is sent for ijk = (size - 1) / 2.
//! - **Errors:** [`ArError`]; the codec's [`igtl::CodecError`] says whether the stream is still in step.
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod client;
pub mod encode;
pub mod error;
pub mod igtl;
pub mod overlay;
pub mod server;
pub mod source;

pub use client::Client;
pub use error::{ArError, Result};
pub use server::{Server, ServerConfig, ServerStats};
pub use source::{FrameImage, StreamFrame, frames_from_records};
