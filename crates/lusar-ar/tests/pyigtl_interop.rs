//! Interop with a real peer: lusar's client reads what pyigtl's server sends (`tests/python/pyigtl_server.py`): a
//! TRANSFORM and an IMAGE whose values both sides know, equal to f32 precision and pixel for pixel. Needs
//! `LUSAR_PYTHON` (a python with pyigtl, which `.ci/run` installs in its venv); prints SKIP without it.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lusar_ar::Client;
use lusar_ar::igtl::message::{Content, ScalarType};
use nalgebra::Matrix4;

/// Seconds the python server keeps sending.
const SERVER_SECONDS: &str = "30";

#[test]
fn lusar_client_reads_pyigtl_server() {
    let Some(py) = std::env::var_os("LUSAR_PYTHON") else {
        println!("SKIP: pyigtl interop needs a python with pyigtl (set LUSAR_PYTHON)");
        return;
    };
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/pyigtl_server.py");
    let mut child = Command::new(py)
        .arg(script)
        .args(["0", SERVER_SECONDS])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("run LUSAR_PYTHON");
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let port: u16 = line
        .strip_prefix("READY ")
        .unwrap_or_else(|| panic!("pyigtl server did not start: {line:?}"))
        .trim()
        .parse()
        .unwrap();
    let mut client = Client::connect(("127.0.0.1", port), Duration::from_secs(10)).unwrap();
    client
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();

    let a = 30f64.to_radians();
    #[rustfmt::skip]
    let expected = Matrix4::new(
        a.cos(), -a.sin(), 0.0, 10.5,
        a.sin(), a.cos(), 0.0, -20.25,
        0.0, 0.0, 1.0, 30.125,
        0.0, 0.0, 0.0, 1.0,
    );
    let (mut transform, mut image) = (None, None);
    let start = Instant::now();
    while (transform.is_none() || image.is_none()) && start.elapsed() < Duration::from_secs(20) {
        let m = client.receive().unwrap();
        match m.content {
            Content::Transform(t) if m.device_name == "ProbeToReference" => transform = Some(t),
            Content::Image(i) if m.device_name == "Image" => image = Some(i),
            _ => {}
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let t = transform.expect("a TRANSFORM from pyigtl");
    let worst = (t.matrix() - expected).abs().max();
    assert!(worst < 1e-5, "TRANSFORM differs by {worst}");
    let i = image.expect("an IMAGE from pyigtl");
    assert_eq!(i.size, [7, 5, 1]);
    assert_eq!(i.scalar_type, ScalarType::U8);
    assert_eq!(
        (i.subvolume_offset, i.subvolume_size),
        ([0, 0, 0], [7, 5, 1])
    );
    let pixels: Vec<u8> = (0..5u8)
        .flat_map(|r| (0..7u8).map(move |c| 10 * r + c))
        .collect();
    assert_eq!(i.pixels, pixels);
    // Direction-times-spacing columns, then the centre: ijk (3, 2, 0) of origin (1, 2, 3) with spacing
    // (0.5, 0.25, 1) is (2.5, 2.5, 3).
    let m = [0.5, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0, 2.5, 2.5, 3.0];
    for (got, want) in i.matrix.iter().zip(m) {
        assert!((f64::from(*got) - want).abs() < 1e-6, "{:?}", i.matrix);
    }
}
