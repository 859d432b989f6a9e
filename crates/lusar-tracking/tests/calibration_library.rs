//! The calibration library's reader: a good folder, and each refusal naming what and where.

mod common;

use std::path::PathBuf;

use common::narrow_rig;
use lusar_camera::formats::CalibratedRig;
use lusar_tracking::read_calibration_library;

/// A fresh folder under the system's temporary directory.
fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "lusar-calibration-library-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_rig(dir: &std::path::Path, file: &str) {
    CalibratedRig::from_stereo_rig(&narrow_rig())
        .write(dir.join(file), true)
        .unwrap();
}

const HEADER: &str = "kind = \"calibration-library\"\nversion = 1\n";

fn entry(name: &str, focus: f64, file: &str) -> String {
    format!("\n[[setting]]\nname = \"{name}\"\nfocus_mm = {focus:?}\nfile = \"{file}\"\n")
}

#[test]
fn a_library_is_read_in_focus_order() {
    let d = folder("good");
    write_rig(&d, "b.json");
    write_rig(&d, "a.json");
    let index = format!(
        "{HEADER}{}{}",
        entry("focus-160", 160.0, "b.json"),
        entry("focus-100", 100.0, "a.json")
    );
    std::fs::write(d.join("library.toml"), index).unwrap();
    let lib = read_calibration_library(&d).unwrap();
    let names: Vec<&str> = lib.settings().iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["focus-100", "focus-160"]);
    assert_eq!(lib.settings()[1].focus_mm, 160.0);
    assert_eq!(lib.settings()[1].file, d.join("b.json"));
    assert_eq!(lib.position("focus-160"), Some(1));
    assert_eq!(lib.settings()[0].rig, narrow_rig());
}

#[test]
fn bad_libraries_are_refused_with_what_and_where() {
    let cases: [(&str, String, &str); 6] = [
        ("empty", HEADER.to_string(), "no setting"),
        (
            "duplicate-name",
            format!(
                "{HEADER}{}{}",
                entry("x", 100.0, "a.json"),
                entry("x", 160.0, "a.json")
            ),
            "`x` appears twice",
        ),
        (
            "duplicate-focus",
            format!(
                "{HEADER}{}{}",
                entry("x", 100.0, "a.json"),
                entry("y", 100.0, "a.json")
            ),
            "same focus_mm",
        ),
        (
            "missing-file",
            format!("{HEADER}{}", entry("x", 100.0, "nothere.json")),
            "nothere.json does not exist",
        ),
        (
            "bad-focus",
            format!("{HEADER}{}", entry("x", -5.0, "a.json")),
            "focus_mm must be positive",
        ),
        (
            "wrong-kind",
            format!(
                "kind = \"probe-marker\"\nversion = 1\n{}",
                entry("x", 100.0, "a.json")
            ),
            "expected `calibration-library`",
        ),
    ];
    for (name, index, expected) in cases {
        let d = folder(name);
        write_rig(&d, "a.json");
        std::fs::write(d.join("library.toml"), index).unwrap();
        let e = read_calibration_library(&d).unwrap_err().to_string();
        assert!(e.contains(expected), "{name}: {e}");
        assert!(e.contains("library.toml"), "{name}: {e}");
    }
    // No index at all: the error names the missing file.
    let d = folder("no-index");
    let e = read_calibration_library(&d).unwrap_err().to_string();
    assert!(e.contains("library.toml"), "{e}");
    // An unknown key is a typo, refused with its line.
    let d = folder("typo");
    write_rig(&d, "a.json");
    std::fs::write(
        d.join("library.toml"),
        format!("{HEADER}\n[[setting]]\nname = \"x\"\nfocus = 100.0\nfile = \"a.json\"\n"),
    )
    .unwrap();
    let e = read_calibration_library(&d).unwrap_err().to_string();
    assert!(e.contains("library.toml:"), "{e}");
}
