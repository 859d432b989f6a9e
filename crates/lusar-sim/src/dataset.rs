//! Writing the dataset: the layout of `docs/virtual-lab.md`.
//!
//! ```text
//! DIR/apparatus.toml  phantom.toml  probe.toml  fiducials.toml  plus-config.xml
//! DIR/<rig>/board/left_XX.png right_XX.png truth.json
//! DIR/<rig>/{calibration,reconstruction,focus}/left_XX.png right_XX.png us.mha truth.json
//! ```
//!
//! Every file is written atomically (a temporary file beside it, then a rename). Nothing is written when any
//! output exists and `force` is not set: the check runs before the first file. The same seed gives the same
//! bytes: PNGs and sequences are encoded deterministically, JSON and TOML are written in a fixed order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use lusar_models::marker_toml::{phantom_fiducials_to_toml, probe_marker_to_toml};
use lusar_ultrasound::config::phantom_toml::phantom_to_toml;
use lusar_ultrasound::homogeneous::HomogeneousMatrix;
use lusar_ultrasound::sequence::{
    FrameFields, FrameTransform, ImageStatus, PixelType, Sequence, TransformStatus, WriteOptions,
    write_sequence,
};

use rayon::prelude::*;

use crate::apparatus::{Job, Kind};
use crate::error::{Result, SimError};
use crate::frame::GreyFrame;
use crate::lab::{Lab, RigRays};
use crate::plus_xml::{device_set_xml, segmentation_parameters};
use crate::truth::{FrameTruth, rows};

/// Seconds between ultrasound frames in the written sequences (their `Timestamp`s).
pub const FRAME_INTERVAL_S: f64 = 0.1;

/// Frames rendered at once per worker thread: enough to keep the workers busy, few enough to bound the memory
/// of encoded frames waiting to be written.
const FRAMES_PER_BATCH_PER_WORKER: usize = 2;

/// One frame rendered and encoded, waiting to be written.
struct EncodedFrame {
    left_png: Vec<u8>,
    right_png: Vec<u8>,
    us: Option<GreyFrame>,
    truth: FrameTruth,
}

/// What to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DatasetOptions {
    /// Replace existing files.
    pub force: bool,
    /// Only these kinds (empty: all).
    pub only: Vec<Kind>,
    /// At most this many frames per part (`None`: all). The poses are the full run's, so the frames written are
    /// the same bytes as the full run's first frames.
    pub max_frames: Option<usize>,
}

/// What was written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DatasetSummary {
    /// Files written.
    pub files: usize,
    /// Bytes written.
    pub bytes: u64,
    /// Frames rendered per part (`<rig>/<kind>`).
    pub frames: BTreeMap<String, usize>,
}

/// Writes `bytes` to `path` atomically (`lusar_io::write_atomic`); refuses to replace an existing file unless
/// `overwrite`.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    lusar_io::write_atomic(path, bytes, overwrite).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => SimError::Exists { path },
        lusar_io::WriteError::Io { path, source } => SimError::Io { path, source },
        lusar_io::WriteError::NotAFile { path } => SimError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
        },
    })
}

fn json<T: serde::Serialize>(what: &str, v: &T) -> Result<Vec<u8>> {
    let mut s = serde_json::to_string_pretty(v).map_err(|source| SimError::Serialize {
        what: what.into(),
        source,
    })?;
    s.push('\n');
    Ok(s.into_bytes())
}

/// The jobs selected by `options`.
pub(crate) fn selected_jobs(lab: &Lab, options: &DatasetOptions) -> Vec<Job> {
    lab.apparatus
        .jobs
        .iter()
        .filter(|j| options.only.is_empty() || options.only.contains(&j.kind))
        .cloned()
        .collect()
}

/// Every path the dataset would write (for the existence check).
fn planned_paths(out: &Path, parts: &[(Job, usize)]) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = [
        "apparatus.toml",
        "phantom.toml",
        "probe.toml",
        "fiducials.toml",
        "plus-config.xml",
    ]
    .iter()
    .map(|f| out.join(f))
    .collect();
    for (job, n) in parts {
        let dir = out.join(&job.rig).join(job.kind.name());
        for i in 0..*n {
            v.push(dir.join(format!("left_{i:02}.png")));
            v.push(dir.join(format!("right_{i:02}.png")));
        }
        if job.kind != Kind::Board {
            v.push(dir.join("us.mha"));
        }
        v.push(dir.join("truth.json"));
    }
    v
}

/// What a run of [`write_dataset`] created: the files that did not exist before and the folders it made, so that
/// a failed run (a full disk, a folder that turns out read-only) can remove them again.
#[derive(Debug, Default)]
struct Created {
    files: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
}

impl Created {
    /// `create_dir_all(d)`, remembering every folder it makes.
    fn mkdir(&mut self, d: &Path) -> Result<()> {
        let mut missing: Vec<PathBuf> = d
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(d).map_err(|e| SimError::Io {
            path: d.to_path_buf(),
            source: e,
        })?;
        missing.reverse();
        self.dirs.extend(missing);
        Ok(())
    }

    /// Removes what the run created: its files, then its folders, deepest first (a folder that holds anything
    /// else stays).
    fn undo(&self) {
        for f in self.files.iter().rev() {
            let _ = std::fs::remove_file(f);
        }
        for d in self.dirs.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// Writes the dataset into `out`; `progress(part, done, total)` is called after each frame. A run that fails
/// part-way removes the files and folders it created (files that existed before, and were not replaced, stay),
/// so `out` is left as it was found unless `force` replaced files in it.
pub fn write_dataset(
    lab: &Lab,
    out: &Path,
    seed: u64,
    options: &DatasetOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<DatasetSummary> {
    let mut created = Created::default();
    let outcome = write_dataset_recording(lab, out, seed, options, progress, &mut created);
    if outcome.is_err() {
        created.undo();
    }
    outcome
}

fn write_dataset_recording(
    lab: &Lab,
    out: &Path,
    seed: u64,
    options: &DatasetOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
    created: &mut Created,
) -> Result<DatasetSummary> {
    let jobs = selected_jobs(lab, options);
    let mut plans = Vec::new();
    for job in &jobs {
        let plan = lab.plan(job, seed)?;
        let n = Lab::frame_count(&plan).min(options.max_frames.unwrap_or(usize::MAX));
        plans.push((plan, n));
    }
    let parts: Vec<(Job, usize)> = plans.iter().map(|(p, n)| (p.job.clone(), *n)).collect();
    if !options.force
        && let Some(p) = planned_paths(out, &parts).into_iter().find(|p| p.exists())
    {
        return Err(SimError::Exists { path: p });
    }
    created.mkdir(out)?;
    let mut summary = DatasetSummary::default();
    let put = |path: PathBuf,
               bytes: &[u8],
               summary: &mut DatasetSummary,
               created: &mut Created|
     -> Result<()> {
        let new = !path.exists();
        write_atomic(&path, bytes, options.force)?;
        if new {
            created.files.push(path);
        }
        summary.files += 1;
        summary.bytes += bytes.len() as u64;
        Ok(())
    };
    let a = &lab.apparatus;
    put(
        out.join("apparatus.toml"),
        a.to_toml()?.as_bytes(),
        &mut summary,
        created,
    )?;
    put(
        out.join("phantom.toml"),
        phantom_to_toml(&lab.phantom).as_bytes(),
        &mut summary,
        created,
    )?;
    put(
        out.join("probe.toml"),
        probe_marker_to_toml(&lab.models.marker).as_bytes(),
        &mut summary,
        created,
    )?;
    put(
        out.join("fiducials.toml"),
        phantom_fiducials_to_toml(&lab.models.fiducials).as_bytes(),
        &mut summary,
        created,
    )?;
    let xml = device_set_xml(&lab.phantom, &segmentation_parameters(&a.ultrasound));
    put(
        out.join("plus-config.xml"),
        xml.as_bytes(),
        &mut summary,
        created,
    )?;
    let mut rays_cache: BTreeMap<String, RigRays> = BTreeMap::new();
    for (plan, n) in &plans {
        let name = format!("{}/{}", plan.rig.name, plan.job.kind.name());
        let dir = out.join(&plan.rig.name).join(plan.job.kind.name());
        created.mkdir(&dir)?;
        if !rays_cache.contains_key(&plan.rig.name) {
            rays_cache.insert(plan.rig.name.clone(), RigRays::new(&plan.cams)?);
        }
        let rays = rays_cache
            .get(&plan.rig.name)
            .ok_or_else(|| SimError::Encode {
                what: name.clone(),
                message: "rays missing".into(),
            })?;
        let mut truth = lab.part_truth(plan, seed);
        let [uw, uh] = a.ultrasound.image_size();
        let mut seq = Sequence::new(uw, uh, PixelType::U8);
        seq.set_spacing_mm(a.ultrasound.spacing_mm)?;
        seq.set_image_orientation(Some("MF".into()));
        seq.fields_mut()
            .insert("UltrasoundImageType".into(), "BRIGHTNESS".into());
        // Frames render and encode in parallel, a batch at a time (each frame's noise is seeded by its name, so
        // the bytes do not depend on the batching); files are written in frame order.
        let batch = FRAMES_PER_BATCH_PER_WORKER * rayon::current_num_threads().max(1);
        for start in (0..*n).step_by(batch) {
            let encoded: Vec<Result<EncodedFrame>> = (start..(start + batch).min(*n))
                .into_par_iter()
                .map(|i| {
                    let f = lab.render_frame(plan, rays, i)?;
                    Ok(EncodedFrame {
                        left_png: f.left.to_png()?,
                        right_png: f.right.to_png()?,
                        us: f.us,
                        truth: f.truth,
                    })
                })
                .collect();
            for (i, f) in (start..).zip(encoded) {
                let f = f?;
                put(
                    dir.join(&f.truth.left_image),
                    &f.left_png,
                    &mut summary,
                    created,
                )?;
                put(
                    dir.join(&f.truth.right_image),
                    &f.right_png,
                    &mut summary,
                    created,
                )?;
                if let (Some(us), Some(cp), Some(cph)) =
                    (&f.us, f.truth.camera_from_probe, plan.camera_from_phantom)
                {
                    let mut fields = FrameFields {
                        timestamp: Some(i as f64 * FRAME_INTERVAL_S),
                        image_status: Some(ImageStatus::Ok),
                        ..Default::default()
                    };
                    for (k, m) in [("ProbeToTracker", cp), ("ReferenceToTracker", rows(&cph))] {
                        fields.transforms.insert(
                            k.into(),
                            FrameTransform {
                                matrix: HomogeneousMatrix { rows: m },
                                status: TransformStatus::Ok,
                            },
                        );
                    }
                    seq.push_frame(us.data(), fields)?;
                }
                truth.frames.push(f.truth);
                progress(&name, i + 1, *n);
            }
        }
        if plan.job.kind != Kind::Board {
            let path = dir.join("us.mha");
            if !path.exists() {
                created.files.push(path.clone());
            }
            write_sequence(
                &path,
                &seq,
                &WriteOptions {
                    compress: true,
                    overwrite: options.force,
                },
            )?;
            summary.files += 1;
            summary.bytes += std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        }
        put(
            dir.join("truth.json"),
            &json("truth", &truth)?,
            &mut summary,
            created,
        )?;
        summary.frames.insert(name, *n);
    }
    Ok(summary)
}
