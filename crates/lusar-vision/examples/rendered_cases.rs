//! Writes the rendered boards of `tests/ground_truth.rs` (a PNG and a truth file per case) for
//! `bench/vision/compare_opencv.py`: `cargo run -p lusar-vision --example rendered_cases -- OUT_DIR`.
//!
//! Truth file: first line `# cols C rows R`, then one `x y` per corner id (`nan nan` where outside the image).

#[allow(dead_code, clippy::all)]
#[path = "../tests/common/render.rs"]
mod render;

#[allow(dead_code)]
#[path = "../tests/common/board_cases.rs"]
mod board_cases;

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Some(dir) = std::env::args().nth(1).map(PathBuf::from) else {
        return Err("usage: rendered_cases OUT_DIR".into());
    };
    std::fs::create_dir_all(&dir)?;
    let cases = board_cases::cases();
    for (name, scene) in &cases {
        let r = render::render(scene);
        r.image.save_png(dir.join(format!("{name}.png")))?;
        let mut text = format!("# cols {} rows {}\n", scene.cols, scene.rows);
        for t in &r.truth {
            match t {
                Some(p) => writeln!(text, "{:.6} {:.6}", p[0], p[1])?,
                None => text.push_str("nan nan\n"),
            }
        }
        std::fs::write(dir.join(format!("{name}.txt")), text)?;
    }
    println!("{} cases written to {}", cases.len(), dir.display());
    Ok(())
}
