//! The bad-input matrix: every command that reads files, run once as it should be (it must succeed), then again
//! with one argument made bad at a time: each input file missing, empty, garbage, truncated, with a NaN, or (images)
//! a text file named `.png`; sequences with a lying header; board sizes `0x0`, `1x1`, `100000x2`; square sizes `0`,
//! `-5`, `NaN`; the output existing (without `--force`) or in a folder that does not exist.
//!
//! Every bad run must exit 2 with one line on stderr (`lusar: error: ...`), no panic, and no output file left (an
//! existing one unchanged). The table of what each run said is `docs/robustness-matrix.md`; this test checks that
//! the file is what the runs print (with `LUSAR_DATA` set, so that every row runs) and rewrites it when
//! `LUSAR_BLESS=1`.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{lusar, s, stderr};

/// One argument of a command line.
#[derive(Clone, Debug)]
enum Arg {
    /// As is.
    Lit(&'static str),
    /// An input file of a kind.
    In(Kind, PathBuf),
    /// An output file (a name in the case's folder).
    Out(&'static str),
    /// A `--board` value.
    Board(&'static str),
    /// A `--square` value.
    Square(&'static str),
}

/// Kinds of input file, each with its bad variants.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Png,
    Toml,
    Json,
    Text,
    Xml,
    Sequence,
}

struct Spec {
    command: &'static str,
    args: Vec<Arg>,
    /// Whether the good run is run first (not for `experiment`, whose good run is the whole study: minutes).
    good_run: bool,
    /// Only the bad variants whose label contains one of these (`None`: all).
    only: Option<&'static [&'static str]>,
}

impl Default for Spec {
    fn default() -> Self {
        Self {
            command: "",
            args: Vec::new(),
            good_run: true,
            only: None,
        }
    }
}

/// A fresh folder; its path has the same length in every run (the pid zero-padded), because records name their
/// input files and the "truncated" rows' line and column numbers depend on those names' length.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lusar-matrix-{:010}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The virtual lab's files (wide rig: 4 board views, 4 calibration frames) and what the chain makes of them.
fn fixture() -> &'static Path {
    static F: OnceLock<PathBuf> = OnceLock::new();
    F.get_or_init(|| {
        let f = scratch("fixture");
        let ok = |args: &[&str]| {
            let o = lusar(args);
            assert!(o.status.success(), "{args:?}: {}", stderr(&o));
            o
        };
        ok(&[
            "simulate",
            "paper",
            "--out",
            s(&f.join("sim")),
            "--only",
            "board",
            "--only",
            "calibration",
            "--only",
            "reconstruction",
            "--max-frames",
            "4",
        ]);
        let board = f.join("sim/wide/board");
        let cal = f.join("sim/wide/calibration");
        let mut args = vec![
            "calibrate",
            "stereo",
            "--board",
            "7x9",
            "--square",
            "5",
            "--left",
        ];
        let lefts: Vec<String> = (0..4)
            .map(|i| s(&board.join(format!("left_0{i}.png"))).to_string())
            .collect();
        let rights: Vec<String> = (0..4)
            .map(|i| s(&board.join(format!("right_0{i}.png"))).to_string())
            .collect();
        args.extend(lefts.iter().map(String::as_str));
        args.push("--right");
        args.extend(rights.iter().map(String::as_str));
        let rig = f.join("rig.json");
        args.extend(["-o", s(&rig)]);
        ok(&args);
        let (l0, r0) = (cal.join("left_00.png"), cal.join("right_00.png"));
        let marker = f.join("sim/probe.toml");
        let mut args = vec!["track", "--rig", s(&rig), "--marker", s(&marker), "--left"];
        let lefts: Vec<String> = (0..4)
            .map(|i| s(&cal.join(format!("left_0{i}.png"))).to_string())
            .collect();
        let rights: Vec<String> = (0..4)
            .map(|i| s(&cal.join(format!("right_0{i}.png"))).to_string())
            .collect();
        args.extend(lefts.iter().map(String::as_str));
        args.push("--right");
        args.extend(rights.iter().map(String::as_str));
        let track = f.join("track.json");
        args.extend(["-o", s(&track)]);
        ok(&args);
        ok(&[
            "track",
            "phantom",
            "--rig",
            s(&rig),
            "--fiducials",
            s(&f.join("sim/fiducials.toml")),
            "--left",
            s(&l0),
            "--right",
            s(&r0),
            "-o",
            s(&f.join("phantom.json")),
        ]);
        // Corners as OpenCV-style text files, for triangulate.
        for side in ["left", "right"] {
            let o = ok(&[
                "detect",
                "--board",
                "7x9",
                "--json",
                s(&board.join(format!("{side}_00.png"))),
            ]);
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let txt: String = v["corners"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| format!("{} {}\n", c[0], c[1]))
                .collect();
            std::fs::write(f.join(format!("{side}.txt")), txt).unwrap();
        }
        // The reconstruction sweep tracked, and an ultrasound calibration of the lab's probe (a record lusar's chain
        // wrote, kept as a fuzzing seed).
        let rec = f.join("sim/wide/reconstruction");
        let mut args = vec!["track", "--rig", s(&rig), "--marker", s(&marker), "--left"];
        let lefts: Vec<String> = (0..4)
            .map(|i| s(&rec.join(format!("left_0{i}.png"))).to_string())
            .collect();
        let rights: Vec<String> = (0..4)
            .map(|i| s(&rec.join(format!("right_0{i}.png"))).to_string())
            .collect();
        args.extend(lefts.iter().map(String::as_str));
        args.push("--right");
        args.extend(rights.iter().map(String::as_str));
        let rtrack = f.join("rtrack.json");
        args.extend(["-o", s(&rtrack)]);
        ok(&args);
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../lusar-fuzz/seeds/calibration-json/us-calibration.json"),
            f.join("us-calibration.json"),
        )
        .unwrap();
        std::fs::write(f.join("model.txt"), "0 0 0\n10 0 0\n0 10 0\n0 0 10\n").unwrap();
        std::fs::write(f.join("measured.txt"), "5 5 5\n5 15 5\n-5 5 5\n5 5 15\n").unwrap();
        f
    })
}

fn data() -> Option<PathBuf> {
    std::env::var_os("LUSAR_DATA").map(PathBuf::from)
}

fn specs() -> Vec<Spec> {
    use Arg::*;
    use Kind::*;
    let f = fixture();
    let board = f.join("sim/wide/board");
    let cal = f.join("sim/wide/calibration");
    let png = |p: PathBuf| In(Png, p);
    // Further images of a list: given as they are (the first of the list stands for them all).
    let fixed = |p: PathBuf| Lit(Box::leak(s(&p).to_string().into_boxed_str()));
    let mut v = vec![
        Spec {
            command: "detect",
            args: vec![
                Lit("detect"),
                Lit("--board"),
                Board("7x9"),
                png(board.join("left_00.png")),
                Lit("--draw"),
                Out("drawn"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "register",
            args: vec![
                Lit("register"),
                Lit("--from"),
                In(Text, f.join("model.txt")),
                Lit("--to"),
                In(Text, f.join("measured.txt")),
                Lit("-o"),
                Out("reg.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "triangulate",
            args: vec![
                Lit("triangulate"),
                Lit("--rig"),
                In(Json, f.join("rig.json")),
                Lit("--left"),
                In(Text, f.join("left.txt")),
                Lit("--right"),
                In(Text, f.join("right.txt")),
                Lit("--board"),
                Board("7x9"),
                Lit("-o"),
                Out("tri.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "calibrate camera",
            args: vec![
                Lit("calibrate"),
                Lit("camera"),
                Lit("--board"),
                Board("7x9"),
                Lit("--square"),
                Square("5"),
                png(board.join("left_00.png")),
                fixed(board.join("left_01.png")),
                fixed(board.join("left_02.png")),
                fixed(board.join("left_03.png")),
                Lit("-o"),
                Out("cam.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "calibrate stereo",
            args: vec![
                Lit("calibrate"),
                Lit("stereo"),
                Lit("--board"),
                Board("7x9"),
                Lit("--square"),
                Square("5"),
                Lit("--left"),
                png(board.join("left_00.png")),
                fixed(board.join("left_01.png")),
                fixed(board.join("left_02.png")),
                fixed(board.join("left_03.png")),
                Lit("--right"),
                png(board.join("right_00.png")),
                fixed(board.join("right_01.png")),
                fixed(board.join("right_02.png")),
                fixed(board.join("right_03.png")),
                Lit("-o"),
                Out("rig.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "track",
            args: vec![
                Lit("track"),
                Lit("--rig"),
                In(Json, f.join("rig.json")),
                Lit("--marker"),
                In(Toml, f.join("sim/probe.toml")),
                Lit("--left"),
                png(cal.join("left_00.png")),
                Lit("--right"),
                png(cal.join("right_00.png")),
                Lit("-o"),
                Out("track.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "track phantom",
            args: vec![
                Lit("track"),
                Lit("phantom"),
                Lit("--rig"),
                In(Json, f.join("rig.json")),
                Lit("--fiducials"),
                In(Toml, f.join("sim/fiducials.toml")),
                Lit("--left"),
                png(cal.join("left_00.png")),
                Lit("--right"),
                png(cal.join("right_00.png")),
                Lit("-o"),
                Out("phantom.json"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "sequence merge",
            args: vec![
                Lit("sequence"),
                Lit("merge"),
                Lit("--sequence"),
                In(Sequence, cal.join("us.mha")),
                Lit("--track"),
                In(Json, f.join("track.json")),
                Lit("--phantom"),
                In(Json, f.join("phantom.json")),
                Lit("-o"),
                Out("merged.mha"),
            ],
            ..Spec::default()
        },
        Spec {
            command: "simulate",
            args: vec![
                Lit("simulate"),
                In(Toml, f.join("sim/apparatus.toml")),
                Lit("--out"),
                Out("sim"),
                Lit("--only"),
                Lit("board"),
                Lit("--max-frames"),
                Lit("1"),
            ],
            ..Spec::default()
        },
    ];
    let rec = f.join("sim/wide/reconstruction");
    let uscal = f.join("us-calibration.json");
    v.push(Spec {
        command: "reconstruct",
        args: vec![
            Lit("reconstruct"),
            Lit("--sequence"),
            In(Sequence, rec.join("us.mha")),
            Lit("--track"),
            In(Json, f.join("rtrack.json")),
            Lit("--us-calibration"),
            In(Json, uscal.clone()),
            Lit("--sphere-radius"),
            Lit("1.25"),
            Lit("-o"),
            Out("rec.json"),
        ],
        ..Spec::default()
    });
    v.push(Spec {
        command: "overlay",
        args: vec![
            Lit("overlay"),
            Lit("--rig"),
            In(Json, f.join("rig.json")),
            Lit("--marker"),
            In(Toml, f.join("sim/probe.toml")),
            Lit("--us-calibration"),
            In(Json, uscal.clone()),
            Lit("--left"),
            png(rec.join("left_00.png")),
            fixed(rec.join("left_01.png")),
            fixed(rec.join("left_02.png")),
            fixed(rec.join("left_03.png")),
            Lit("--right"),
            png(rec.join("right_00.png")),
            fixed(rec.join("right_01.png")),
            fixed(rec.join("right_02.png")),
            fixed(rec.join("right_03.png")),
            Lit("--ultrasound"),
            In(Sequence, rec.join("us.mha")),
            Lit("--out"),
            Out("ov"),
        ],
        ..Spec::default()
    });
    v.push(Spec {
        command: "serve",
        args: vec![
            Lit("serve"),
            Lit("--track"),
            In(Json, f.join("rtrack.json")),
            Lit("--us-calibration"),
            In(Json, uscal),
            Lit("--sequence"),
            In(Sequence, rec.join("us.mha")),
            Lit("--port"),
            Lit("0"),
            Lit("--frames"),
            Lit("1"),
        ],
        ..Spec::default()
    });
    // The study itself takes minutes: no good run, and only the variants that cannot be a valid study file (an
    // empty or cut study file can be one, and would run the whole study).
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/studies/split-b.toml");
    v.push(Spec {
        command: "experiment",
        args: vec![
            Lit("experiment"),
            Lit("paper"),
            Lit("--config"),
            In(Toml, study),
            Lit("--apparatus"),
            In(Toml, f.join("sim/apparatus.toml")),
            Lit("--out"),
            Out("study"),
        ],
        good_run: false,
        only: Some(&["missing", "garbage", "a number NaN", "output"]),
    });
    if let Some(d) = data() {
        let fcal = d.join("plus-fcal-1.2");
        v.push(Spec {
            command: "calibrate ultrasound",
            args: vec![
                Lit("calibrate"),
                Lit("ultrasound"),
                Lit("--plus-config"),
                In(
                    Xml,
                    fcal.join("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml"),
                ),
                Lit("--calibration"),
                In(Sequence, fcal.join("fCal_Test_Calibration_3NWires.igs.mha")),
                Lit("--validation"),
                In(Sequence, fcal.join("fCal_Test_Validation_3NWires.igs.mha")),
                Lit("-o"),
                Out("us.json"),
            ],
            ..Spec::default()
        });
    }
    // "" placeholders (kept so that a spec reads like its command line) are dropped.
    for spec in &mut v {
        spec.args.retain(|a| !matches!(a, Arg::Lit("")));
    }
    v
}

/// The bad variants of an input of `kind`: (label, file name, bytes); `None` bytes: the file does not exist.
fn bad_inputs(kind: Kind, good: &Path) -> Vec<(&'static str, String, Option<Vec<u8>>)> {
    let name = good.file_name().unwrap().to_str().unwrap().to_string();
    let bytes = std::fs::read(good).unwrap();
    let half = bytes[..bytes.len() / 2].to_vec();
    let mut v = vec![
        ("missing", name.clone(), None),
        ("empty", name.clone(), Some(Vec::new())),
        ("truncated (first half)", name.clone(), Some(half)),
    ];
    match kind {
        Kind::Png => v.push((
            "a text file named .png",
            name,
            Some(b"this is not an image\n".to_vec()),
        )),
        Kind::Sequence => {
            let text = String::from_utf8_lossy(&bytes);
            if let Some(line) = text.lines().find(|l| l.starts_with("DimSize")) {
                let mut dims: Vec<u64> = line
                    .split('=')
                    .nth(1)
                    .unwrap()
                    .split_whitespace()
                    .map(|w| w.parse().unwrap())
                    .collect();
                dims[2] *= 1000;
                let lie = format!("DimSize = {} {} {}", dims[0], dims[1], dims[2]);
                let mut lying = bytes.clone();
                let at = text.find(line).unwrap();
                lying.splice(at..at + line.len(), lie.bytes());
                v.push((
                    "a header claiming 1000x the frames",
                    name.clone(),
                    Some(lying),
                ));
            }
            v.push((
                "garbage",
                name,
                Some(b"ObjectType = Image\nNDims = 3\nthis is not a header\n".to_vec()),
            ));
        }
        _ => {
            v.push((
                "garbage",
                name.clone(),
                Some(b"\x01\x02 this is not a file of this kind {[<\n".to_vec()),
            ));
            // A number the command reads made NaN (`nan` in TOML, where it is a float): the first value outside
            // quotes, or in PLUS XML the segmentation's pixel spacing (its attributes are all quoted).
            let text = String::from_utf8_lossy(&bytes).to_string();
            let nan = if kind == Kind::Toml { "nan" } else { "NaN" };
            let start = match kind {
                Kind::Xml => text
                    .find("ApproximateSpacingMmPerPixel=\"")
                    .map(|i| i + "ApproximateSpacingMmPerPixel=\"".len()),
                _ => first_unquoted_number(&text),
            };
            if let Some(i) = start {
                let end = text[i..]
                    .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
                    .map_or(text.len(), |e| i + e);
                let replaced = format!("{}{nan}{}", &text[..i], &text[end..]);
                v.push(("a number NaN", name, Some(replaced.into_bytes())));
            }
        }
    }
    v
}

/// Where the first number outside a quoted string starts (a value, not part of a name).
fn first_unquoted_number(text: &str) -> Option<usize> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let mut quoted = false;
        let b = line.as_bytes();
        for (i, &c) in b.iter().enumerate() {
            if c == b'"' {
                quoted = !quoted;
            } else if !quoted
                && c.is_ascii_digit()
                && (i == 0
                    || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'))
            {
                return Some(offset + i);
            }
        }
        offset += line.len();
    }
    None
}

/// Bad-looking inputs that are valid by design: (command, bad argument, why it runs). These rows must exit 0.
const ACCEPTED: &[(&str, &str, &str)] = &[(
    "simulate",
    "`apparatus.toml`: empty",
    "every apparatus field is optional: an empty file is the paper preset",
)];

/// A bad variant of one argument: (label, replacement, the existing output to keep unchanged, the case's folder).
type Variant = (String, String, Option<(PathBuf, Vec<u8>)>, PathBuf);

/// One run of a case: its command line built from `spec` with argument `bad_at` replaced by `replacement`.
struct Case {
    command: &'static str,
    what: String,
    args: Vec<String>,
    outputs: Vec<PathBuf>,
    unchanged: Option<(PathBuf, Vec<u8>)>,
    dir: PathBuf,
}

fn build(spec: &Spec, dir: &Path, replace: Option<(usize, String)>) -> (Vec<String>, Vec<PathBuf>) {
    let mut args = Vec::new();
    let mut outputs = Vec::new();
    for (i, a) in spec.args.iter().enumerate() {
        let value = match a {
            Arg::Lit(l) => l.to_string(),
            Arg::In(_, p) => s(p).to_string(),
            Arg::Out(name) => {
                let p = dir.join(name);
                outputs.push(p.clone());
                s(&p).to_string()
            }
            Arg::Board(b) | Arg::Square(b) => b.to_string(),
        };
        match &replace {
            Some((at, r)) if *at == i => {
                if let Arg::Out(_) = a {
                    outputs.pop();
                    outputs.push(PathBuf::from(r));
                }
                args.push(r.clone());
            }
            _ => args.push(value),
        }
    }
    (args, outputs)
}

fn cases(spec: &Spec, n: &mut usize) -> Vec<Case> {
    let mut out = Vec::new();
    let next_dir = |n: &mut usize| {
        *n += 1;
        scratch(&format!("case-{n}"))
    };
    for (i, a) in spec.args.iter().enumerate() {
        let variants: Vec<Variant> = match a {
            Arg::In(kind, good) => bad_inputs(*kind, good)
                .into_iter()
                .map(|(label, name, bytes)| {
                    let dir = next_dir(n);
                    let p = dir.join("input").join(&name);
                    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                    if let Some(b) = bytes {
                        std::fs::write(&p, b).unwrap();
                    }
                    (format!("`{}`: {label}", name), s(&p).to_string(), None, dir)
                })
                .collect(),
            Arg::Board(_) => ["0x0", "1x1", "100000x2"]
                .into_iter()
                .map(|b| (format!("`--board {b}`"), b.to_string(), None, next_dir(n)))
                .collect(),
            Arg::Square(_) => ["0", "-5", "NaN"]
                .into_iter()
                .map(|q| (format!("`--square {q}`"), q.to_string(), None, next_dir(n)))
                .collect(),
            Arg::Out(name) => {
                let d1 = next_dir(n);
                let existing = d1.join(name);
                let before = b"a file of the user's\n".to_vec();
                std::fs::write(&existing, &before).unwrap();
                let d2 = next_dir(n);
                let missing = d2.join("no-such-folder").join(name);
                let mut v = vec![(
                    format!("output `{name}` exists (no `--force`)"),
                    s(&existing).to_string(),
                    Some((existing.clone(), before)),
                    d1,
                )];
                // `simulate --out` and `detect --draw` create their folder: a missing parent is theirs to make.
                if !matches!(
                    spec.command,
                    "simulate" | "detect" | "overlay" | "experiment"
                ) {
                    v.push((
                        format!("output `{name}` in a folder that does not exist"),
                        s(&missing).to_string(),
                        None,
                        d2,
                    ));
                }
                v
            }
            Arg::Lit(_) => Vec::new(),
        };
        for (what, replacement, unchanged, dir) in variants {
            if spec
                .only
                .is_some_and(|only| !only.iter().any(|o| what.contains(o)))
            {
                continue;
            }
            let (args, outputs) = build(spec, &dir, Some((i, replacement)));
            out.push(Case {
                command: spec.command,
                what,
                args,
                outputs,
                unchanged,
                dir,
            });
        }
    }
    out
}

fn normalise(text: &str, case_dir: &Path) -> String {
    let mut t = text.replace(s(case_dir), "D").replace(s(fixture()), "F");
    if let Some(d) = data() {
        t = t.replace(s(&d), "$LUSAR_DATA");
    }
    t.replace('|', "\\|")
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_under(&p));
            } else {
                v.push(p);
            }
        }
    }
    v
}

#[test]
fn every_command_refuses_every_bad_input_with_exit_2_one_line_and_nothing_written() {
    let mut table = String::from(
        "<!-- Written by crates/lusar/tests/bad_input_matrix.rs (LUSAR_BLESS=1 rewrites it); do not edit. -->\n\
         # The bad-input matrix\n\n\
         Every command that reads files, run with one argument made bad at a time (`F/` is the test's virtual-lab\n\
         fixture, `D/` the case's own folder). Every row: exit code 2, one line on stderr, no panic, no output file\n\
         left (an existing one unchanged), checked by `bad_input_matrix.rs`; each command's good run succeeds first.\n\n\
         | command | bad argument | exit | message (stderr) |\n| --- | --- | --- | --- |\n",
    );
    let mut failures = Vec::new();
    let mut n = 0;
    let mut rows = 0;
    for spec in specs() {
        if spec.good_run {
            // The good run first: the bad runs below must fail because of what was changed.
            let dir = scratch(&format!("good-{}", spec.command.replace(' ', "-")));
            let (args, outputs) = build(&spec, &dir, None);
            let refs: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = lusar(&refs);
            assert!(
                o.status.success(),
                "{}: the good run failed: {}",
                spec.command,
                stderr(&o)
            );
            assert!(
                outputs.iter().all(|p| p.exists()),
                "{}: outputs missing",
                spec.command
            );
        }
        for case in cases(&spec, &mut n) {
            let refs: Vec<&str> = case.args.iter().map(String::as_str).collect();
            let o = lusar(&refs);
            let e = stderr(&o);
            let line = e.trim_end();
            let code = o.status.code();
            let mut wrong = Vec::new();
            let accepted = ACCEPTED
                .iter()
                .find(|(c, w, _)| *c == case.command && *w == case.what);
            if let Some((_, _, why)) = accepted {
                if code != Some(0) {
                    wrong.push(format!("exit {code:?} where it should run ({why})"));
                }
                table.push_str(&format!(
                    "| `{}` | {} | 0 | (runs: {why}) |\n",
                    case.command, case.what
                ));
                rows += 1;
                if !wrong.is_empty() {
                    failures.push(format!(
                        "{} with {}: {}",
                        case.command,
                        case.what,
                        wrong.join(", ")
                    ));
                }
                continue;
            }
            if code != Some(2) {
                wrong.push(format!("exit {code:?}"));
            }
            if e.contains("panicked") {
                wrong.push("a panic".into());
            }
            if line.lines().count() != 1 || !line.starts_with("lusar: error: ") {
                wrong.push("not one `lusar: error:` line".into());
            }
            for p in &case.outputs {
                let kept = case.unchanged.as_ref().filter(|(k, _)| k == p);
                let now = std::fs::read(p).ok();
                if let Some((_, before)) = kept {
                    if now.as_ref() != Some(before) {
                        wrong.push(format!("{} changed", p.display()));
                    }
                } else if now.is_some() || p.exists() {
                    wrong.push(format!("{} written", p.display()));
                }
            }
            let stray: Vec<PathBuf> = files_under(&case.dir)
                .into_iter()
                .filter(|p| {
                    !p.starts_with(case.dir.join("input"))
                        && Some(p) != case.unchanged.as_ref().map(|u| &u.0)
                })
                .collect();
            if !stray.is_empty() {
                wrong.push(format!("files left: {stray:?}"));
            }
            if !wrong.is_empty() {
                failures.push(format!(
                    "{} with {}: {} ({})",
                    case.command,
                    case.what,
                    wrong.join(", "),
                    line
                ));
            }
            let message = normalise(
                line.strip_prefix("lusar: error: ").unwrap_or(line),
                &case.dir,
            );
            table.push_str(&format!(
                "| `{}` | {} | {} | {} |\n",
                case.command,
                case.what,
                code.map_or("signal".into(), |c| c.to_string()),
                message
            ));
            rows += 1;
        }
    }
    println!("{rows} bad runs");
    assert!(
        failures.is_empty(),
        "{} of {rows} bad runs wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/robustness-matrix.md");
    if std::env::var_os("LUSAR_BLESS").is_some() {
        std::fs::write(&doc, &table).unwrap();
    } else if data().is_some() {
        let committed = std::fs::read_to_string(&doc).unwrap_or_default();
        assert!(
            committed == table,
            "docs/robustness-matrix.md is not what the runs print: rerun with LUSAR_BLESS=1 and review the diff"
        );
    } else {
        println!(
            "SKIP: the comparison with docs/robustness-matrix.md needs every row (set LUSAR_DATA)"
        );
    }
}
