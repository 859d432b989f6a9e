//! A [`StreamFrame`] as OpenIGTLink messages (see [`crate::source`] for the names and matrices).

use nalgebra::Matrix4;

use crate::igtl::message::{ScalarType, status_code};
use crate::igtl::{
    CodecError, Content, HEADER_VERSION_2, Image, Message, Status, Timestamp, Transform,
};
use crate::source::{IMAGE, IMAGE_TO_PROBE, PROBE_TO_REFERENCE, StreamFrame};

/// v3 metadata key PlusServer uses for a transform's validity.
pub const TRANSFORM_STATUS_KEY: &str = "TransformStatus";

fn message(
    version: u16,
    device: &str,
    ts: Timestamp,
    content: Content,
    meta: &[(&str, &str)],
) -> Message {
    let mut m = Message::new(device, ts, content);
    m.version = version;
    if version == HEADER_VERSION_2 {
        m.metadata = meta
            .iter()
            .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
            .collect();
    }
    m
}

/// A TRANSFORM message.
pub fn transform_message(
    version: u16,
    device: &str,
    matrix: &Matrix4<f64>,
    ts: Timestamp,
) -> Result<Vec<u8>, CodecError> {
    message(
        version,
        device,
        ts,
        Content::Transform(Transform::from_matrix(matrix)),
        &[(TRANSFORM_STATUS_KEY, "OK")],
    )
    .encode()
}

/// A STATUS message.
pub fn status_message(
    version: u16,
    device: &str,
    code: u16,
    error_name: &str,
    text: &str,
    ts: Timestamp,
) -> Result<Vec<u8>, CodecError> {
    message(
        version,
        device,
        ts,
        Content::Status(Status {
            code,
            subcode: 0,
            error_name: error_name.into(),
            message: text.into(),
        }),
        &[],
    )
    .encode()
}

/// The IMAGE message of a frame (`None` when the frame has no image or no pose to place it).
pub fn image_message(
    version: u16,
    frame: &StreamFrame,
    ts: Timestamp,
) -> Result<Option<Vec<u8>>, CodecError> {
    let (Some(img), Some(m)) = (&frame.image, frame.image_to_reference()) else {
        return Ok(None);
    };
    let scalar = if img.sixteen_bit {
        ScalarType::U16
    } else {
        ScalarType::U8
    };
    let image = Image::from_ijk_to_world(img.width, img.height, scalar, img.pixels.to_vec(), &m);
    message(version, IMAGE, ts, Content::Image(image), &[])
        .encode()
        .map(Some)
}

/// The transform messages of a frame, concatenated: ProbeToReference (or a STATUS saying it is not tracked) and
/// ImageToProbe.
pub fn transform_messages(
    version: u16,
    frame: &StreamFrame,
    ts: Timestamp,
) -> Result<Vec<u8>, CodecError> {
    let mut out = match &frame.reference_from_probe {
        Some(m) => transform_message(version, PROBE_TO_REFERENCE, m, ts)?,
        None => status_message(
            version,
            PROBE_TO_REFERENCE,
            status_code::NOT_READY,
            "NOT_TRACKED",
            &format!("frame {}: the probe was not tracked", frame.index),
            ts,
        )?,
    };
    out.extend(transform_message(
        version,
        IMAGE_TO_PROBE,
        &frame.image_to_probe,
        ts,
    )?);
    Ok(out)
}
