//! Point files (JSON, CSV, OpenCV-style text) and ROS camera_info: round trips and errors that name file and line.

use lusar_camera::formats::{CalibratedCamera, CalibratedRig};
use lusar_camera::{
    BoardSpec, CameraError, CameraModel, Distortion, PointView, PointViews, RectifyScaling,
    RosCameraInfo, StereoRig, ViewPoint,
};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

fn views() -> PointViews {
    let board = BoardSpec::new(3, 2)
        .unwrap()
        .with_square_size(25.0 / 3.0)
        .unwrap();
    let view = |name: &str, k: f64| PointView {
        name: name.into(),
        points: (0..6)
            .map(|id| ViewPoint {
                id,
                board: board.point(id),
                image: [100.0 + f64::from(id) * k / 3.0, 50.0 + k / 7.0],
            })
            .collect(),
    };
    PointViews {
        image_size: Some((640, 480)),
        views: vec![view("left01", 1.0), view("left02", 2.0)],
    }
}

fn line_of(e: &CameraError) -> u64 {
    match e {
        CameraError::BadRecord { line, .. } => *line,
        other => panic!("expected BadRecord, got {other:?}"),
    }
}

#[test]
fn json_and_csv_round_trip_exactly() {
    let v = views();
    let j = v.to_json_string().unwrap();
    assert_eq!(PointViews::from_json_str(&j, "p.json").unwrap(), v);
    let c = v.to_csv_string().unwrap();
    assert!(c.contains("\nview,id,board_x,board_y,board_z,u,v\n"));
    assert_eq!(PointViews::from_csv_str(&c, "p.csv").unwrap(), v);
    // columns in another order, comments and blank lines
    let shuffled = "# made by hand\n\nu,v,view,id,board_x,board_y,board_z\n1,2,a,0,0,0,0\n3,4,a,1,1,0,0\n# mid comment\n5,6,a,2,0,1,0\n7,8,a,3,1,1,0\n";
    let p = PointViews::from_csv_str(shuffled, "s.csv").unwrap();
    assert_eq!(
        p.views[0].points[2],
        ViewPoint {
            id: 2,
            board: [0.0, 1.0, 0.0],
            image: [5.0, 6.0]
        }
    );
    assert_eq!(p.image_size, None);
    // atomic files, no overwrite
    let dir = lusar_testdata::scratch("formats_points");
    v.write_csv(dir.join("p.csv"), false).unwrap();
    v.write_json(dir.join("p.json"), false).unwrap();
    assert!(matches!(
        v.write_csv(dir.join("p.csv"), false),
        Err(CameraError::FileExists { .. })
    ));
    assert_eq!(PointViews::read_csv(dir.join("p.csv")).unwrap(), v);
    assert_eq!(PointViews::read_json(dir.join("p.json")).unwrap(), v);
}

#[test]
fn csv_errors_name_the_line() {
    let good = views().to_csv_string().unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let header_line = lines.iter().position(|l| l.starts_with("view,")).unwrap();
    let with = |i: usize, new: &str| {
        let mut l = lines.clone();
        l[i] = new;
        l.join("\n") + "\n"
    };
    // NaN on the 3rd data row
    let row = header_line + 3;
    let e = PointViews::from_csv_str(&with(row, "left01,2,0,0,0,NaN,1"), "p.csv").unwrap_err();
    assert_eq!(line_of(&e), row as u64 + 1, "{e}");
    assert!(
        e.to_string().starts_with(&format!("p.csv:{}:", row + 1))
            && e.to_string().contains("column u"),
        "{e}"
    );
    // truncated row (the file cut in the middle of a line)
    let cut = &good[..good.len() - 12];
    let e = PointViews::from_csv_str(cut, "p.csv").unwrap_err();
    assert_eq!(line_of(&e), cut.lines().count() as u64, "{e}");
    assert!(e.to_string().contains("truncated"), "{e}");
    // cut between fields, then a line break added: a field count error
    let cut2 = format!("{}\n", &good[..good.rfind(',').unwrap()]);
    let e = PointViews::from_csv_str(&cut2, "p.csv").unwrap_err();
    assert_eq!(line_of(&e), cut2.lines().count() as u64, "{e}");
    assert!(e.to_string().contains("6 fields, the header has 7"), "{e}");
    // missing column
    let e = PointViews::from_csv_str(&with(header_line, "view,id,board_x,board_y,u,v"), "p.csv")
        .unwrap_err();
    assert!(
        e.to_string().contains("board_z") && line_of(&e) == header_line as u64 + 1,
        "{e}"
    );
    // duplicated id: the second occurrence's line
    let e = PointViews::from_csv_str(&with(row, "left01,0,0,0,0,1,1"), "p.csv").unwrap_err();
    assert_eq!(line_of(&e), row as u64 + 1, "{e}");
    assert!(e.to_string().contains("already used"), "{e}");
    // a view with too few points
    let few = format!("{good}lonely,0,0,0,0,1,1\nlonely,1,1,0,0,2,1\n");
    let e = PointViews::from_csv_str(&few, "p.csv").unwrap_err();
    assert_eq!(line_of(&e), good.lines().count() as u64 + 1, "{e}");
    assert!(e.to_string().contains("at least 4"), "{e}");
    // an empty file
    assert!(matches!(
        PointViews::from_csv_str("# only a comment\n", "p.csv"),
        Err(CameraError::BadRecord { .. })
    ));
}

#[test]
fn json_errors() {
    let good = views().to_json_string().unwrap();
    let cut = &good[..good.len() * 2 / 3];
    match PointViews::from_json_str(cut, "p.json") {
        Err(CameraError::Json { line, column, .. }) => {
            assert!(line == cut.lines().count() && column > 0)
        }
        other => panic!("{other:?}"),
    }
    let nan = good.replacen("100.0", "NaN", 1);
    assert!(matches!(
        PointViews::from_json_str(&nan, "p.json"),
        Err(CameraError::Json { .. })
    ));
    let missing = good.replacen("\"board\"", "\"bord\"", 1);
    assert!(
        matches!(PointViews::from_json_str(&missing, "p.json"), Err(CameraError::Json { source, .. }) if source.to_string().contains("board"))
    );
    let mut v = views();
    v.views[1].points[3].id = 1;
    let dup = serde_json::to_string(&serde_json::json!({"format": "lusar-points", "version": 1, "image_size": [640, 480], "views": v.views})).unwrap();
    let e = PointViews::from_json_str(&dup, "p.json").unwrap_err();
    assert!(
        e.to_string().contains("view 'left02' point 3 (id 1)"),
        "{e}"
    );
    assert!(v.to_json_string().is_err(), "the writer checks too");
}

#[test]
fn opencv_txt_views() {
    let board = BoardSpec::new(3, 2)
        .unwrap()
        .with_square_size(30.0)
        .unwrap();
    let txt = "244.1 94.2\n274.5 94.0\n304.9,93.8\n\n244.0 124.6\n274.4 124.4\n304.8 124.2\n";
    let v = PointViews::view_from_opencv_txt_str(txt, "left01.txt", "left01", &board).unwrap();
    assert_eq!(v.points.len(), 6);
    assert_eq!(
        v.points[4],
        ViewPoint {
            id: 4,
            board: [30.0, 30.0, 0.0],
            image: [274.4, 124.4]
        }
    );
    let e = PointViews::view_from_opencv_txt_str("1 2\n3 x\n", "a.txt", "a", &board).unwrap_err();
    assert_eq!(line_of(&e), 2);
    let e = PointViews::view_from_opencv_txt_str(&txt[..txt.len() - 12], "a.txt", "a", &board)
        .unwrap_err();
    assert!(
        e.to_string().contains("5 corners, the 3x2 board has 6"),
        "{e}"
    );
    let e = PointViews::view_from_opencv_txt_str("1 2 3\n", "a.txt", "a", &board).unwrap_err();
    assert_eq!(line_of(&e), 1);
}

fn model(fx: f64) -> CameraModel {
    CameraModel::new(
        640,
        480,
        fx,
        fx + 0.1,
        320.0 / 3.0 + 200.0,
        240.0,
        0.0,
        Distortion::from_array([-0.28, 0.03, 1e-3 / 3.0, -1e-4, 0.15]),
    )
    .unwrap()
}

#[test]
fn ros_camera_info_round_trip() {
    let mono = RosCameraInfo::mono("narrow_stereo/left", &model(530.0));
    let text = mono.to_yaml_string().unwrap();
    for key in [
        "image_width: 640",
        "camera_name: narrow_stereo/left",
        "distortion_model: plumb_bob",
        "projection_matrix:\n  rows: 3\n  cols: 4",
    ] {
        assert!(text.contains(key), "{key}\n{text}");
    }
    assert_eq!(RosCameraInfo::from_yaml_str(&text, "l.yaml").unwrap(), mono);
    assert_eq!(mono.rectification, Matrix3::identity());

    let rfl = Isometry3::from_parts(
        Translation3::new(-4.0, 0.01, 0.02),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.003, -0.002, 0.001)),
    );
    let stereo = StereoRig::new(model(530.0), model(535.0), rfl).unwrap();
    let mut rig = CalibratedRig::from_stereo_rig(&stereo);
    assert!(
        RosCameraInfo::stereo_pair(&rig, "left", "right").is_err(),
        "needs a rectification"
    );
    rig.rectification = Some(stereo.rectify(RectifyScaling::ValidOnly).unwrap());
    let (l, r) = RosCameraInfo::stereo_pair(&rig, "left", "right").unwrap();
    let rect = rig.rectification.as_ref().unwrap();
    assert_eq!(l.projection, rect.p1);
    assert_eq!(r.projection, rect.p2);
    assert!(
        r.projection[(0, 3)] < 0.0,
        "ROS Tx = -f B for the right camera"
    );
    for (info, name) in [(&l, "left.yaml"), (&r, "right.yaml")] {
        assert_eq!(
            &RosCameraInfo::from_yaml_str(&info.to_yaml_string().unwrap(), name).unwrap(),
            info
        );
    }
    let bad = text.replace("plumb_bob", "equidistant");
    match RosCameraInfo::from_yaml_str(&bad, "l.yaml") {
        Err(CameraError::BadKey { key, line, .. }) => {
            assert_eq!((key.as_str(), line), ("distortion_model", 8))
        }
        other => panic!("{other:?}"),
    }
    let _ = CalibratedCamera::from_model(model(1.0));
}

/// Found by `lusar-fuzz` (target opencv-yaml): a distortion matrix claiming 2^63 rows overflowed `rows * cols` and
/// panicked; it is refused with the key and line named.
#[test]
fn ros_camera_info_with_an_overflowing_matrix_size_is_refused_not_a_panic() {
    let text = RosCameraInfo::mono("left", &model(530.0))
        .to_yaml_string()
        .unwrap();
    let lying = text.replacen(
        "rows: 1\n  cols: 5",
        "rows: 9223372036854775808\n  cols: 5",
        1,
    );
    assert_ne!(lying, text, "the distortion matrix's size is in the text");
    let e = RosCameraInfo::from_yaml_str(&lying, "l.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("distortion_coefficients"), "{e}");
}
