//! `lusar detect`: checkerboard corners with their ids, per image.

use std::path::Path;

use lusar_vision::detector::{BoardDetector, CheckerboardDetector};
use lusar_vision::draw::draw_detection;
use lusar_vision::pixel_aspect::{AspectDetector, check_pixel_aspect, pixel_aspect_for};
use lusar_vision::{BoardSpec, GreyImage};
use serde::Serialize;

use crate::cli::DetectArgs;
use crate::commands::parse_board;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{Outputs, check_folder_to_create, write_atomic};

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
    // Every drawing is planned before any image is read: an existing one (without --force), or two images with one
    // stem (a/x.jpg and b/x.jpg would both be drawn to x.detected.png, even with --force), are refused up front.
    let mut outputs = Outputs::new(args.force);
    if let Some(dir) = &args.draw {
        check_folder_to_create(dir).bad_input()?;
        let mut drawn: std::collections::HashMap<std::path::PathBuf, &Path> = Default::default();
        for image in &args.images {
            let target = drawn_path(dir, image);
            if let Some(first) = drawn.insert(target.clone(), image) {
                return Err(Failure::BadInput(anyhow::anyhow!(
                    "{} and {} would both be drawn to {}: draw images with one name in separate runs",
                    first.display(),
                    image.display(),
                    target.display()
                )));
            }
            outputs
                .file_in_new_folder(
                    &drawn_path(dir, image),
                    &format!("--draw of {}", image.display()),
                )
                .bad_input()?;
        }
        outputs.create_folder(dir).bad_input()?;
    }
    if let Some(a) = args.pixel_aspect {
        check_pixel_aspect(a)
            .map_err(|e| anyhow::anyhow!("--pixel-aspect {a}: {e}"))
            .bad_input()?;
    }
    let detector = AspectDetector {
        inner: CheckerboardDetector::default(),
        aspect: args.pixel_aspect,
    };
    let mut found_any = 0;
    let mut said_field = false;
    for path in &args.images {
        let image = GreyImage::load(path)
            .map_err(anyhow::Error::new)
            .bad_input()?;
        let (aspect, guessed) = pixel_aspect_for(image.width(), image.height(), args.pixel_aspect);
        if guessed && !said_field {
            eprintln!(
                "note: {} is {}x{}, taken as one field of an interlaced frame (pixel aspect {aspect}; corners in \
                 the field's pixels); --pixel-aspect 1 to not",
                path.display(),
                image.width(),
                image.height()
            );
            said_field = true;
        }
        let detection = detector
            .detect(&image, &spec)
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
            let png = draw_detection(&image, d)
                .encode_png()
                .map_err(|e| anyhow::Error::new(e).context(target.display().to_string()))
                .job_failed()?;
            write_atomic(&target, &png, args.force).bad_input()?;
            outputs.wrote(&target);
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
    outputs.keep();
    if !args.json {
        say!("{found_any} of {} images with a board", args.images.len());
    }
    Ok(())
}
