//! One field of an interlaced frame (every other line, pixels twice as tall as wide): `lusar detect` and
//! `lusar calibrate` find the board with square pixels and give corners in the field's own pixels.

mod common;

use std::path::{Path, PathBuf};

use common::{lusar, s, stderr};
use lusar_vision::GreyImage;

fn scratch(name: &str) -> PathBuf {
    lusar_testdata::scratch(name)
}

/// The even lines of `frame`, as a PNG at `out`.
fn even_field(frame: &Path, out: &Path) {
    let img = GreyImage::load(frame).unwrap();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data: Vec<u8> = img
        .data()
        .chunks_exact(w)
        .step_by(2)
        .flat_map(|row| row.iter().copied())
        .collect();
    let field = GreyImage::from_raw(w as u32, h.div_ceil(2) as u32, data).unwrap();
    std::fs::write(out, field.encode_png().unwrap()).unwrap();
}

fn corners(o: &std::process::Output) -> Vec<(u32, [f64; 2])> {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ids = v["ids"].as_array().unwrap();
    let xy = v["corners"].as_array().unwrap();
    ids.iter()
        .zip(xy)
        .map(|(i, c)| {
            (
                i.as_u64().unwrap() as u32,
                [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()],
            )
        })
        .collect()
}

#[test]
fn a_field_is_detected_in_its_own_pixels_and_said_so() {
    let d = scratch("field");
    let lab = d.join("lab");
    let o = lusar(&[
        "simulate",
        "paper",
        "--out",
        s(&lab),
        "--only",
        "board",
        "--max-frames",
        "4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let frame = lab.join("wide/board/left_00.png");
    let field = d.join("field.png");
    even_field(&frame, &field);

    let full = lusar(&["detect", "--board", "7x9", "--json", s(&frame)]);
    let half = lusar(&["detect", "--board", "7x9", "--json", s(&field)]);
    assert!(half.status.success(), "{}", stderr(&half));
    assert!(
        stderr(&half).contains("taken as one field of an interlaced frame"),
        "{}",
        stderr(&half)
    );
    let (full, half) = (corners(&full), corners(&half));
    assert_eq!(half.len(), 63, "every corner of the field found");
    // Field row r is frame row 2r: a frame corner at y is at y / 2 in the field.
    let mut d2: Vec<f64> = half
        .iter()
        .map(|(id, p)| {
            let q = full.iter().find(|(j, _)| j == id).unwrap().1;
            (p[0] - q[0]).hypot(p[1] - q[1] / 2.0)
        })
        .collect();
    d2.sort_by(f64::total_cmp);
    let median = d2[d2.len() / 2];
    println!(
        "field corners against the frame's: median {median:.3} px, max {:.3} px",
        d2[d2.len() - 1]
    );
    assert!(median < 0.1, "median {median}");

    // Calibrated from fields, the wide camera's fy is half its fx (square pixels in the frame).
    let mut fields = Vec::new();
    for i in 0..4 {
        let f = d.join(format!("field_{i}.png"));
        even_field(&lab.join(format!("wide/board/left_0{i}.png")), &f);
        fields.push(s(&f).to_string());
    }
    let mut args = vec!["calibrate", "camera", "--board", "7x9", "--square", "5"];
    args.extend(fields.iter().map(String::as_str));
    let cal = lusar(&args);
    let out = String::from_utf8_lossy(&cal.stdout).to_string();
    assert!(cal.status.success(), "{}", stderr(&cal));
    let line = out.lines().find(|l| l.starts_with("camera: fx")).unwrap();
    let num = |key: &str| -> f64 {
        line.split(key)
            .nth(1)
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let ratio = num("fx ") / num("fy ");
    assert!((ratio - 2.0).abs() < 0.01, "{line}");

    // Told square pixels, the field is detected as it is; a nonsense aspect is refused.
    let flat = lusar(&["detect", "--board", "7x9", "--pixel-aspect", "1", s(&field)]);
    assert!(
        flat.status.success() && !stderr(&flat).contains("field"),
        "{}",
        stderr(&flat)
    );
    let bad = lusar(&["detect", "--board", "7x9", "--pixel-aspect", "0", s(&field)]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("--pixel-aspect 0"),
        "{}",
        stderr(&bad)
    );
}
