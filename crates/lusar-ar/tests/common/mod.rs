//! Helpers shared by the integration tests: synthetic stream frames whose values say which frame they are, and a
//! receiving client that counts what it gets.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use lusar_ar::igtl::{CodecError, Content};
use lusar_ar::{Client, FrameImage, StreamFrame};
use nalgebra::{Matrix4, Rotation3, Translation3, Vector3};

/// Frame `i`'s pose: translation x = i mm (so a receiver can tell frames apart), a rotation that varies.
pub fn pose(i: usize) -> Matrix4<f64> {
    (Translation3::new(i as f64, -20.0 + 0.5 * i as f64, 150.0)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), 0.01 * i as f64)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.4))
    .to_homogeneous()
}

/// A calibration-like ImageToProbe: rotation, translation, spacing 0.2 x 0.25 mm.
pub fn image_to_probe() -> Matrix4<f64> {
    let mut m = (Translation3::new(-5.0, 2.0, 10.0)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), 0.1))
    .to_homogeneous();
    for r in 0..3 {
        m[(r, 0)] *= 0.2;
        m[(r, 1)] *= 0.25;
        m[(r, 2)] *= 0.225;
    }
    m
}

/// Frame `i` with a `w` x `h` image whose first pixel is `i mod 256`.
pub fn frame(i: usize, w: u16, h: u16) -> StreamFrame {
    let mut pixels = vec![0u8; usize::from(w) * usize::from(h)];
    for (k, p) in pixels.iter_mut().enumerate() {
        *p = ((k * 7 + i) % 256) as u8;
    }
    StreamFrame {
        index: i,
        reference_from_probe: Some(pose(i)),
        image_to_probe: image_to_probe(),
        image: Some(FrameImage {
            width: w,
            height: h,
            sixteen_bit: false,
            pixels: Arc::from(pixels),
        }),
    }
}

/// What a receiving client saw.
#[derive(Debug, Default)]
pub struct Received {
    /// The frame index decoded from each ProbeToReference (translation x), in order.
    pub probe_frames: Vec<usize>,
    /// IMAGE messages.
    pub images: usize,
    /// ImageToProbe messages.
    pub image_to_probe: usize,
    /// How the connection ended.
    pub end: String,
}

/// Connects and reads until `frames` IMAGE messages came or the stream ends (or 20 s pass without a message).
pub fn receive_frames(addr: SocketAddr, frames: usize) -> Received {
    let mut client = Client::connect(addr, Duration::from_secs(5)).expect("connect");
    client
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut got = Received::default();
    while got.images < frames {
        match client.receive() {
            Ok(m) => match (&m.content, m.device_name.as_str()) {
                (Content::Transform(t), "ProbeToReference") => {
                    got.probe_frames.push(t.matrix()[(0, 3)].round() as usize)
                }
                (Content::Transform(_), "ImageToProbe") => got.image_to_probe += 1,
                (Content::Image(_), _) => got.images += 1,
                _ => {}
            },
            Err(CodecError::Closed) => {
                got.end = "closed".into();
                break;
            }
            Err(e) => {
                got.end = e.to_string();
                break;
            }
        }
    }
    got
}

/// Peak resident set size of this process (kB), from /proc/self/status `VmHWM`; `None` where there is no /proc.
pub fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}
