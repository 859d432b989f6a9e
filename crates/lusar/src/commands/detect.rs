//! `lusar detect`: checkerboard corners with their ids, per image.

use std::path::Path;

use lusar_vision::detector::{DetectorConfig, detect_board};
use lusar_vision::draw::draw_detection;
use lusar_vision::{BoardSpec, GreyImage};
use serde::Serialize;

use crate::cli::DetectArgs;
use crate::commands::parse_board;
use crate::failure::{BadInput, Failure};
use crate::io::check_output;

#[derive(Serialize)]
struct ImageOut {
    file: String,
    found: bool,
    complete: bool,
    corners: Vec<[f64; 2]>,
    ids: Vec<u32>,
}

fn drawn_path(dir: &Path, image: &Path) -> std::path::PathBuf {
    let stem = image
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "image".into());
    dir.join(format!("{stem}.detected.png"))
}

pub fn run(args: &DetectArgs) -> Result<(), Failure> {
    let (cols, rows) = parse_board(&args.board).bad_input()?;
    let spec = BoardSpec::new(cols as u32, rows as u32)
        .map_err(|e| anyhow::anyhow!("--board {}: {e}", args.board))
        .bad_input()?;
    if let Some(dir) = &args.draw {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))
            .bad_input()?;
        for image in &args.images {
            check_output(&drawn_path(dir, image), args.force).bad_input()?;
        }
    }
    let config = DetectorConfig::default();
    let mut found_any = 0;
    for path in &args.images {
        let image = GreyImage::load(path)
            .map_err(anyhow::Error::new)
            .bad_input()?;
        let detection = detect_board(&image, &spec, &config)
            .map_err(|e| anyhow::Error::new(e).context(path.display().to_string()))
            .bad_input()?;
        let out = ImageOut {
            file: path.display().to_string(),
            found: detection.is_some(),
            complete: detection.as_ref().is_some_and(|d| d.is_complete()),
            corners: detection
                .as_ref()
                .map(|d| d.corners.iter().map(|c| c.xy).collect())
                .unwrap_or_default(),
            ids: detection
                .as_ref()
                .map(|d| d.corners.iter().map(|c| c.id).collect())
                .unwrap_or_default(),
        };
        if out.found {
            found_any += 1;
        }
        if let (Some(dir), Some(d)) = (&args.draw, &detection) {
            let target = drawn_path(dir, path);
            let tmp = dir.join(format!(
                ".{}.tmp-{}",
                target
                    .file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_default(),
                std::process::id()
            ));
            let drawn = draw_detection(&image, d);
            drawn
                .save_png(&tmp)
                .map_err(anyhow::Error::new)
                .bad_input()?;
            std::fs::rename(&tmp, &target)
                .map_err(|e| {
                    anyhow::anyhow!("cannot move output into place at {}: {e}", target.display())
                })
                .bad_input()?;
        }
        if args.json {
            say!(
                "{}",
                serde_json::to_string(&out).map_err(|e| Failure::Job(e.into()))?
            );
        } else {
            let state = match (out.found, out.complete) {
                (true, true) => "complete",
                (true, false) => "partial",
                _ => "not found",
            };
            say!("{}: {state}, {} corners", out.file, out.corners.len());
        }
    }
    if !args.json {
        say!("{found_any} of {} images with a board", args.images.len());
    }
    Ok(())
}
