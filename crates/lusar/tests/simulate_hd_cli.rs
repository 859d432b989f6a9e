//! `lusar simulate hd`: the HD laparoscope preset's board views (1920x1080, squares 66-90 px, defocused), and
//! `lusar detect` finding every corner of one of them.

mod common;

use common::{lusar, s, stderr};
use lusar_vision::GreyImage;

#[test]
fn the_hd_preset_renders_board_views_that_detect_finds_whole() {
    let d = lusar_testdata::scratch("simulate-hd");
    let lab = d.join("lab");
    let o = lusar(&["simulate", "hd", "--out", s(&lab), "--max-frames", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let left = lab.join("hd/board/left_00.png");
    let img = GreyImage::load(&left).unwrap();
    assert_eq!((img.width(), img.height()), (1920, 1080));
    let apparatus = std::fs::read_to_string(lab.join("apparatus.toml")).unwrap();
    assert!(apparatus.contains("name = \"hd\""), "{apparatus}");
    let o = lusar(&["detect", "--board", "7x9", "--json", s(&left)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ids"].as_array().unwrap().len(), 63, "{v}");
    let _ = std::fs::remove_dir_all(&d);
}
