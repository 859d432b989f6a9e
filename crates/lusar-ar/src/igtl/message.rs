//! The message contents lusar reads and writes: TRANSFORM, IMAGE, STATUS, and the query types GET_, STT_, STP_,
//! RTS_ (spec, "Message types", <http://openigtlink.org/protocols/v2_index.html>). All numbers big-endian.

use nalgebra::Matrix4;

use super::codec::CodecError;

/// Bytes of a TRANSFORM body: 12 `f32`.
pub const TRANSFORM_BODY_SIZE: usize = 48;
/// Bytes of the IMAGE header that precedes the pixels.
pub const IMAGE_HEADER_SIZE: usize = 72;
/// Bytes of the STATUS body before its message text (code, subcode, error name).
pub const STATUS_FIXED_SIZE: usize = 30;
/// Bytes of the STATUS `ERROR_NAME` field.
pub const STATUS_ERROR_NAME_SIZE: usize = 20;
/// IMAGE header version lusar writes (the spec's only one).
pub const IMAGE_HEADER_VERSION: u16 = 1;

/// STATUS codes (spec, "STATUS", <http://openigtlink.org/protocols/v2_status.html>) that lusar uses.
pub mod status_code {
    /// Status invalid (a query not understood).
    pub const INVALID: u16 = 0;
    /// OK.
    pub const OK: u16 = 1;
    /// Not found (a GET_ for a device the server does not have).
    pub const NOT_FOUND: u16 = 4;
    /// Device busy (the server is full).
    pub const BUSY: u16 = 6;
    /// Device not ready (the probe is not tracked in this frame).
    pub const NOT_READY: u16 = 13;
}

/// TRANSFORM (spec, "TRANSFORM", <http://openigtlink.org/protocols/v2_transform.html>): the upper 3x4 of a
/// homogeneous matrix as 12 `f32` in the order `R11 R21 R31 R12 R22 R32 R13 R23 R33 TX TY TZ`, i.e. the three
/// columns of the 3x3 part, then the translation. Lengths in the sender's unit (lusar: mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The 12 values in wire order.
    pub values: [f32; 12],
}

impl Transform {
    /// From a 4x4 homogeneous matrix (its last row is not sent).
    pub fn from_matrix(m: &Matrix4<f64>) -> Self {
        let mut values = [0f32; 12];
        for c in 0..4 {
            for r in 0..3 {
                values[c * 3 + r] = m[(r, c)] as f32;
            }
        }
        Self { values }
    }

    /// The 4x4 matrix (last row `0 0 0 1`).
    pub fn matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        for c in 0..4 {
            for r in 0..3 {
                m[(r, c)] = f64::from(self.values[c * 3 + r]);
            }
        }
        m
    }

    pub(crate) fn encode(&self, out: &mut Vec<u8>) {
        for v in self.values {
            out.extend_from_slice(&v.to_be_bytes());
        }
    }

    pub(crate) fn decode(content: &[u8]) -> Result<Self, CodecError> {
        if content.len() != TRANSFORM_BODY_SIZE {
            return Err(CodecError::BadContent {
                type_name: "TRANSFORM".into(),
                reason: format!(
                    "{} bytes, the spec says {TRANSFORM_BODY_SIZE}",
                    content.len()
                ),
            });
        }
        let mut values = [0f32; 12];
        for (v, chunk) in values.iter_mut().zip(content.chunks_exact(4)) {
            *v = f32::from_be_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
        Ok(Self { values })
    }
}

/// IMAGE scalar types (spec, "IMAGE", `SCALAR_TYPE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarType {
    /// 2: int8.
    I8,
    /// 3: uint8.
    U8,
    /// 4: int16.
    I16,
    /// 5: uint16.
    U16,
    /// 6: int32.
    I32,
    /// 7: uint32.
    U32,
    /// 10: float32.
    F32,
    /// 11: float64.
    F64,
}

impl ScalarType {
    /// The wire code.
    pub fn code(self) -> u8 {
        match self {
            Self::I8 => 2,
            Self::U8 => 3,
            Self::I16 => 4,
            Self::U16 => 5,
            Self::I32 => 6,
            Self::U32 => 7,
            Self::F32 => 10,
            Self::F64 => 11,
        }
    }

    /// From a wire code.
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            2 => Self::I8,
            3 => Self::U8,
            4 => Self::I16,
            5 => Self::U16,
            6 => Self::I32,
            7 => Self::U32,
            10 => Self::F32,
            11 => Self::F64,
            _ => return None,
        })
    }

    /// Bytes of one scalar.
    pub fn bytes(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

/// IMAGE `ENDIAN` of the pixel data: 1 big, 2 little.
pub const ENDIAN_BIG: u8 = 1;
/// See [`ENDIAN_BIG`].
pub const ENDIAN_LITTLE: u8 = 2;
/// IMAGE `COORD`: 1 RAS (lusar sends this: the matrix is used as is, in the reference frame's own axes).
pub const COORD_RAS: u8 = 1;
/// IMAGE `COORD`: 2 LPS.
pub const COORD_LPS: u8 = 2;

/// IMAGE (spec, "IMAGE", <http://openigtlink.org/protocols/v2_image.html>): a 72-byte header, then the pixels.
///
/// Header: `VERSION` u16, `NUM_COMPONENTS` u8, `SCALAR_TYPE` u8, `ENDIAN` u8, `COORD` u8, `SIZE` 3 x u16 (i, j, k),
/// `MATRIX` 12 x f32 = `TX TY TZ SX SY SZ NX NY NZ PX PY PZ`: the i, j and k axes' directions times their spacings
/// (columns of the ijk-to-world matrix), then the world position of the image's centre; `SUBVOL_OFFSET` 3 x u16,
/// `SUBVOL_SIZE` 3 x u16. The pixels (of the subvolume) follow with i fastest, then j, then k.
///
/// The centre is the voxel-centre midpoint `ijk = ((size - 1) / 2)` as pyigtl writes and reads it (`messages.py`,
/// `ImageMessage._pack_content`): with lusar's convention that pixel (0, 0) is the centre of the top-left pixel, the
/// ijk-to-world matrix a peer rebuilds maps pixel indices exactly as lusar's `image_to_reference` does.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Components per pixel (1 for B-mode).
    pub components: u8,
    /// Scalar type.
    pub scalar_type: ScalarType,
    /// [`ENDIAN_BIG`] or [`ENDIAN_LITTLE`] (of the pixels only; the header is big-endian).
    pub endian: u8,
    /// [`COORD_RAS`] or [`COORD_LPS`].
    pub coordinate: u8,
    /// Size (i, j, k) in pixels.
    pub size: [u16; 3],
    /// `TX .. NZ, PX PY PZ` as sent.
    pub matrix: [f32; 12],
    /// Subvolume offset (i, j, k).
    pub subvolume_offset: [u16; 3],
    /// Subvolume size (i, j, k).
    pub subvolume_size: [u16; 3],
    /// The subvolume's pixels.
    pub pixels: Vec<u8>,
}

impl Image {
    /// A whole 2D image (`size = (width, height, 1)`) placed by `ijk_to_world` (pixel indices to world mm; its
    /// third column is the slice's normal times its thickness).
    pub fn from_ijk_to_world(
        width: u16,
        height: u16,
        scalar_type: ScalarType,
        pixels: Vec<u8>,
        ijk_to_world: &Matrix4<f64>,
    ) -> Self {
        let size = [width, height, 1];
        let mut matrix = [0f32; 12];
        for c in 0..3 {
            for r in 0..3 {
                matrix[c * 3 + r] = ijk_to_world[(r, c)] as f32;
            }
        }
        let centre = ijk_to_world
            * nalgebra::Vector4::new(
                (f64::from(size[0]) - 1.0) / 2.0,
                (f64::from(size[1]) - 1.0) / 2.0,
                (f64::from(size[2]) - 1.0) / 2.0,
                1.0,
            );
        for r in 0..3 {
            matrix[9 + r] = centre[r] as f32;
        }
        Self {
            components: 1,
            scalar_type,
            endian: ENDIAN_LITTLE,
            coordinate: COORD_RAS,
            size,
            matrix,
            subvolume_offset: [0, 0, 0],
            subvolume_size: size,
            pixels,
        }
    }

    /// The ijk-to-world matrix (inverse of [`Self::from_ijk_to_world`]'s centring).
    pub fn ijk_to_world(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        for c in 0..3 {
            for r in 0..3 {
                m[(r, c)] = f64::from(self.matrix[c * 3 + r]);
            }
        }
        let mut origin = nalgebra::Vector3::new(
            f64::from(self.matrix[9]),
            f64::from(self.matrix[10]),
            f64::from(self.matrix[11]),
        );
        for c in 0..3 {
            let half = (f64::from(self.size[c]) - 1.0) / 2.0;
            for r in 0..3 {
                origin[r] -= m[(r, c)] * half;
            }
        }
        for r in 0..3 {
            m[(r, 3)] = origin[r];
        }
        m
    }

    /// Bytes the pixels of the subvolume take.
    fn pixel_bytes(&self) -> u64 {
        self.subvolume_size
            .iter()
            .fold(1u64, |a, &s| a.saturating_mul(u64::from(s)))
            .saturating_mul(u64::from(self.components))
            .saturating_mul(self.scalar_type.bytes() as u64)
    }

    fn check(&self) -> Result<(), String> {
        if self.components == 0 {
            return Err("0 components".into());
        }
        if self.endian != ENDIAN_BIG && self.endian != ENDIAN_LITTLE {
            return Err(format!("endian {} (1 big, 2 little)", self.endian));
        }
        if self.coordinate != COORD_RAS && self.coordinate != COORD_LPS {
            return Err(format!("coordinate {} (1 RAS, 2 LPS)", self.coordinate));
        }
        for a in 0..3 {
            let end = u32::from(self.subvolume_offset[a]) + u32::from(self.subvolume_size[a]);
            if end > u32::from(self.size[a]) {
                return Err(format!(
                    "subvolume {:?}+{:?} outside the image {:?}",
                    self.subvolume_offset, self.subvolume_size, self.size
                ));
            }
        }
        if self.pixel_bytes() != self.pixels.len() as u64 {
            return Err(format!(
                "{} pixel bytes, the header says {}",
                self.pixels.len(),
                self.pixel_bytes()
            ));
        }
        Ok(())
    }

    pub(crate) fn encode(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        self.check().map_err(|reason| CodecError::BadContent {
            type_name: "IMAGE".into(),
            reason,
        })?;
        out.extend_from_slice(&IMAGE_HEADER_VERSION.to_be_bytes());
        out.extend_from_slice(&[
            self.components,
            self.scalar_type.code(),
            self.endian,
            self.coordinate,
        ]);
        for s in self.size {
            out.extend_from_slice(&s.to_be_bytes());
        }
        for v in self.matrix {
            out.extend_from_slice(&v.to_be_bytes());
        }
        for s in self.subvolume_offset.iter().chain(&self.subvolume_size) {
            out.extend_from_slice(&s.to_be_bytes());
        }
        out.extend_from_slice(&self.pixels);
        Ok(())
    }

    pub(crate) fn decode(content: &[u8]) -> Result<Self, CodecError> {
        let bad = |reason: String| CodecError::BadContent {
            type_name: "IMAGE".into(),
            reason,
        };
        if content.len() < IMAGE_HEADER_SIZE {
            return Err(bad(format!(
                "{} bytes, shorter than the {IMAGE_HEADER_SIZE}-byte image header",
                content.len()
            )));
        }
        let u16_at = |o: usize| u16::from_be_bytes([content[o], content[o + 1]]);
        let version = u16_at(0);
        if version != IMAGE_HEADER_VERSION {
            return Err(bad(format!("image header version {version}")));
        }
        let scalar_type = ScalarType::from_code(content[3])
            .ok_or_else(|| bad(format!("scalar type {}", content[3])))?;
        let mut matrix = [0f32; 12];
        for (i, v) in matrix.iter_mut().enumerate() {
            let o = 12 + 4 * i;
            *v = f32::from_be_bytes([content[o], content[o + 1], content[o + 2], content[o + 3]]);
        }
        let image = Self {
            components: content[2],
            scalar_type,
            endian: content[4],
            coordinate: content[5],
            size: [u16_at(6), u16_at(8), u16_at(10)],
            matrix,
            subvolume_offset: [u16_at(60), u16_at(62), u16_at(64)],
            subvolume_size: [u16_at(66), u16_at(68), u16_at(70)],
            pixels: content[IMAGE_HEADER_SIZE..].to_vec(),
        };
        image.check().map_err(bad)?;
        Ok(image)
    }
}

/// STATUS (spec, "STATUS", <http://openigtlink.org/protocols/v2_status.html>): `CODE` u16, `SUBCODE` i64,
/// `ERROR_NAME` 20 bytes NUL-padded, `STATUS_MESSAGE` NUL-terminated text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Status {
    /// Status code ([`status_code`]).
    pub code: u16,
    /// Device-specific subcode.
    pub subcode: i64,
    /// Short error name (at most 20 ASCII bytes).
    pub error_name: String,
    /// Message text (ASCII).
    pub message: String,
}

impl Status {
    pub(crate) fn encode(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        super::header::check_name(&self.error_name, STATUS_ERROR_NAME_SIZE, "error name")?;
        out.extend_from_slice(&self.code.to_be_bytes());
        out.extend_from_slice(&self.subcode.to_be_bytes());
        let mut name = [0u8; STATUS_ERROR_NAME_SIZE];
        name[..self.error_name.len()].copy_from_slice(self.error_name.as_bytes());
        out.extend_from_slice(&name);
        out.extend(self.message.bytes().filter(|&b| b != 0));
        out.push(0);
        Ok(())
    }

    pub(crate) fn decode(content: &[u8]) -> Result<Self, CodecError> {
        if content.len() < STATUS_FIXED_SIZE {
            return Err(CodecError::BadContent {
                type_name: "STATUS".into(),
                reason: format!("{} bytes, fewer than {STATUS_FIXED_SIZE}", content.len()),
            });
        }
        let text = |bytes: &[u8]| {
            let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
            String::from_utf8_lossy(&bytes[..end]).into_owned()
        };
        let mut sub = [0u8; 8];
        sub.copy_from_slice(&content[2..10]);
        Ok(Self {
            code: u16::from_be_bytes([content[0], content[1]]),
            subcode: i64::from_be_bytes(sub),
            error_name: text(&content[10..STATUS_FIXED_SIZE]),
            message: text(&content[STATUS_FIXED_SIZE..]),
        })
    }
}

/// A message's content.
#[derive(Clone, Debug, PartialEq)]
pub enum Content {
    /// TRANSFORM.
    Transform(Transform),
    /// IMAGE.
    Image(Image),
    /// STATUS.
    Status(Status),
    /// `GET_<TYPE>`: a request for the current `<TYPE>` of the device named in the header (all devices when it is
    /// empty). The body is empty.
    Get(String),
    /// `STT_<TYPE>`: start streaming `<TYPE>`; the body (e.g. STT_TDATA's resolution) is kept as is.
    Start(String, Vec<u8>),
    /// `STP_<TYPE>`: stop streaming `<TYPE>`. The body is empty.
    Stop(String),
    /// `RTS_<TYPE>`: the reply to STT_/STP_; lusar sends one status byte (0 success, 1 error, as RTS_TDATA).
    Rts(String, Vec<u8>),
    /// Any other type, its body as is (a receiver skips what it does not know).
    Other(String, Vec<u8>),
}

/// The `TYPE` prefixes of the query messages.
const PREFIXES: [&str; 4] = ["GET_", "STT_", "STP_", "RTS_"];

impl Content {
    /// The `TYPE` field of this content.
    pub fn type_name(&self) -> String {
        match self {
            Self::Transform(_) => "TRANSFORM".into(),
            Self::Image(_) => "IMAGE".into(),
            Self::Status(_) => "STATUS".into(),
            Self::Get(t) => format!("{}{t}", PREFIXES[0]),
            Self::Start(t, _) => format!("{}{t}", PREFIXES[1]),
            Self::Stop(t) => format!("{}{t}", PREFIXES[2]),
            Self::Rts(t, _) => format!("{}{t}", PREFIXES[3]),
            Self::Other(t, _) => t.clone(),
        }
    }

    pub(crate) fn encode(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        match self {
            Self::Transform(t) => t.encode(out),
            Self::Image(i) => i.encode(out)?,
            Self::Status(s) => s.encode(out)?,
            Self::Get(_) | Self::Stop(_) => {}
            Self::Start(_, b) | Self::Rts(_, b) | Self::Other(_, b) => out.extend_from_slice(b),
        }
        Ok(())
    }

    /// Decodes the content of a message of type `type_name`.
    pub(crate) fn decode(type_name: &str, content: &[u8]) -> Result<Self, CodecError> {
        Ok(match type_name {
            "TRANSFORM" => Self::Transform(Transform::decode(content)?),
            "IMAGE" => Self::Image(Image::decode(content)?),
            "STATUS" => Self::Status(Status::decode(content)?),
            t => {
                let (prefix, rest) = t.split_at(t.len().min(4));
                match (prefix, rest.is_empty()) {
                    ("GET_", false) => Self::Get(rest.into()),
                    ("STT_", false) => Self::Start(rest.into(), content.to_vec()),
                    ("STP_", false) => Self::Stop(rest.into()),
                    ("RTS_", false) => Self::Rts(rest.into(), content.to_vec()),
                    _ => Self::Other(t.into(), content.to_vec()),
                }
            }
        })
    }
}
