//! The dataset on disk: same seed, same bytes; no overwriting without `force`; bad parameters give clear errors.

use std::path::{Path, PathBuf};

use lusar_sim::apparatus::{Apparatus, Job, Kind};
use lusar_sim::truth::PartTruth;
use lusar_sim::{DatasetOptions, Lab, Models, SimError, write_dataset};

/// A dataset folder that does not exist yet, inside a fresh scratch folder.
fn tmp(name: &str) -> PathBuf {
    lusar_testdata::scratch(name).join("dataset")
}

fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

fn small() -> (Lab, DatasetOptions) {
    let mut a = Apparatus::paper();
    a.jobs = vec![
        Job {
            rig: "narrow-100".into(),
            kind: Kind::Board,
        },
        Job {
            rig: "narrow-100".into(),
            kind: Kind::Calibration,
        },
    ];
    let opts = DatasetOptions {
        max_frames: Some(2),
        ..Default::default()
    };
    (Lab::new(a, Models::paper()).unwrap(), opts)
}

#[test]
fn same_seed_same_bytes_and_no_silent_overwrite() {
    let (lab, opts) = small();
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    write_dataset(&lab, &a, 5, &opts, &mut |_, _, _| {}).unwrap();
    write_dataset(&lab, &b, 5, &opts, &mut |_, _, _| {}).unwrap();
    write_dataset(&lab, &c, 6, &opts, &mut |_, _, _| {}).unwrap();
    let (fa, fb, fc) = (files(&a), files(&b), files(&c));
    assert!(fa.len() >= 5 + 2 * 4 + 1 + 2, "{}", fa.len());
    assert_eq!(fa, fb, "the same seed gives the same bytes");
    let differ = fa.iter().zip(&fc).filter(|(x, y)| x.1 != y.1).count();
    assert!(differ > 0 && fa.iter().any(|(p, _)| p.ends_with("us.mha")));
    // The truth reads back and names the files next to it.
    let t = PartTruth::read(&a.join("narrow-100/calibration/truth.json")).unwrap();
    assert_eq!(t.frames.len(), 2);
    assert!(
        a.join("narrow-100/calibration")
            .join(&t.frames[1].left_image)
            .exists()
    );
    assert_eq!(t.frames[0].echoes.len(), 9);
    // Writing again without force is refused before anything is written; with force it replaces.
    let e = write_dataset(&lab, &a, 5, &opts, &mut |_, _, _| {}).unwrap_err();
    assert!(matches!(e, SimError::Exists { .. }), "{e}");
    assert!(e.to_string().contains("--force"));
    let forced = DatasetOptions {
        force: true,
        ..opts.clone()
    };
    write_dataset(&lab, &a, 5, &forced, &mut |_, _, _| {}).unwrap();
    assert_eq!(files(&a), fb);
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_bytes_do_not_depend_on_the_number_of_threads() {
    let (lab, mut opts) = small();
    // Three frames with two or three workers: the batches of the parallel writer split the part differently.
    opts.max_frames = Some(3);
    let dirs = [tmp("t1"), tmp("t2"), tmp("t3")];
    for (threads, d) in [1, 2, 3].into_iter().zip(&dirs) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| write_dataset(&lab, d, 5, &opts, &mut |_, _, _| {}))
            .unwrap();
    }
    let one = files(&dirs[0]);
    assert!(one.iter().any(|(p, _)| p.ends_with("left_02.png")));
    for d in &dirs[1..] {
        assert_eq!(files(d), one, "{}", d.display());
    }
    for d in dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_written_sequences_and_config_read_back() {
    let (lab, opts) = small();
    let d = tmp("read");
    write_dataset(&lab, &d, 3, &opts, &mut |_, _, _| {}).unwrap();
    let seq = lusar_ultrasound::read_sequence(d.join("narrow-100/calibration/us.mha")).unwrap();
    assert_eq!(seq.frame_count(), 2);
    let f = seq.frame(0).unwrap();
    f.rigid_transform("ProbeToTracker").unwrap();
    f.rigid_transform("ReferenceToTracker").unwrap();
    let ds = lusar_ultrasound::read_device_set(d.join("plus-config.xml")).unwrap();
    assert_eq!(ds.phantom.unwrap().patterns.len(), 3);
    assert!(ds.segmentation.is_some());
    let ph =
        lusar_ultrasound::config::phantom_toml::read_phantom_toml(d.join("phantom.toml")).unwrap();
    assert_eq!(ph.patterns, lab.phantom.patterns);
    lusar_models::marker_toml::read_probe_marker(d.join("probe.toml")).unwrap();
    lusar_models::marker_toml::read_phantom_fiducials(d.join("fiducials.toml")).unwrap();
    let again = Apparatus::read_toml(d.join("apparatus.toml")).unwrap();
    assert_eq!(again, lab.apparatus);
    let _ = std::fs::remove_dir_all(d);
}

fn refused(a: Apparatus, needle: &str) {
    let e = Lab::new(a, Models::paper())
        .and_then(|lab| {
            let jobs = lab.apparatus.jobs.clone();
            for j in &jobs {
                lab.plan(j, 1)?;
            }
            Ok(())
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains(needle), "expected {needle:?} in: {e}");
    println!("{e}");
}

#[test]
fn bad_parameters_give_clear_errors() {
    let mut a = Apparatus::paper();
    a.rigs[0].baseline_mm = -5.0;
    refused(a, "rigs[0].baseline_mm: -5 must be positive");

    let mut a = Apparatus::paper();
    a.board.squares = [2, 10];
    refused(a, "board.squares");

    let mut a = Apparatus::paper();
    a.board.square_mm = 30.0;
    refused(a, "board is too large for the view");

    let mut a = Apparatus::paper();
    a.rigs[1].focus_mm = 400.0;
    refused(a, "outside the lens's focus range");

    let mut a = Apparatus::paper();
    a.rigs[0].working_distance_mm = 10.0;
    a.jobs
        .retain(|j| j.rig == "narrow-100" && j.kind == Kind::Calibration);
    refused(a, "outside every view");

    let mut a = Apparatus::paper();
    a.phantom.n_width_mm = 2.0;
    refused(a, "phantom.diagonal_inset_mm");

    let mut a = Apparatus::paper();
    a.probe.tape_mm = [45.0, 9.0];
    refused(a, "outside the");

    // Counts are bounded: every pose is drawn even when few frames are rendered (issue 17: `views = 100000000`
    // with `--max-frames 1` ran without bound).
    let mut a = Apparatus::paper();
    a.board.views = lusar_sim::MAX_BOARD_VIEWS + 1;
    refused(a, "board.views: 10001 views is more than MAX_BOARD_VIEWS");
    let mut a = Apparatus::paper();
    a.poses.calibration.count = lusar_sim::MAX_SWEEP_POSES + 1;
    refused(a, "poses.calibration.count");
    let mut a = Apparatus::paper();
    a.poses.max_attempts_per_pose = usize::MAX;
    refused(a, "poses.max_attempts_per_pose");

    let mut a = Apparatus::paper();
    a.jobs.push(Job {
        rig: "nowhere".into(),
        kind: Kind::Board,
    });
    refused(a, "no rig is named \"nowhere\"");

    let e = Apparatus::from_toml_str(
        "[board]\nsquare_mm = 5.0\ncolour = 3\n",
        Path::new("lab.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("lab.toml:3:"), "{e}");
    let e = Apparatus::from_toml_str("[ultrasound]\ndepth_mm = -20.0\n", Path::new("lab.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("ultrasound.depth_mm"), "{e}");
    // A partial file keeps the preset's other values.
    let a = Apparatus::from_toml_str("[board]\nviews = 12\n", Path::new("lab.toml")).unwrap();
    assert_eq!(a.board.views, 12);
    assert_eq!(a.rigs, Apparatus::paper().rigs);
}

#[test]
fn errors_keep_their_cause_as_source() {
    use std::error::Error as _;
    // A camera the camera model refuses: the camera model's error is the source, the field stays in the message.
    let mut a = Apparatus::paper();
    a.rigs[0].left.fx = -5.0;
    let e = a.validate().unwrap_err();
    assert!(matches!(e, SimError::InvalidCamera { .. }), "{e}");
    let text = e.to_string();
    assert!(text.starts_with("apparatus: rigs[0].left: "), "{text}");
    let cause = e.source().expect("the camera model's refusal is kept");
    assert!(
        cause.downcast_ref::<lusar_camera::CameraError>().is_some(),
        "{cause:?}"
    );
    assert!(text.contains(&cause.to_string()), "{text}");

    // A truth file that is not JSON: serde_json's error is the source; the message keeps the file and line.
    let dir = lusar_testdata::scratch("sim-error-source");
    let path = dir.join("truth.json");
    std::fs::write(&path, "{\n  \"version\": 1,\n  oops\n}\n").unwrap();
    let e = PartTruth::read(&path).unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with(&format!("{}:3: ", path.display())),
        "{text}"
    );
    let cause = e.source().expect("the parser's error is kept");
    assert!(
        cause.downcast_ref::<serde_json::Error>().is_some(),
        "{cause:?}"
    );
}
