//! Writes the paper dataset as `lusar simulate paper --out DIR --seed N` does, from a release build of this crate
//! alone (no CLI, so no release build of the whole workspace is needed to time it):
//!
//! ```sh
//! cargo build --release -p lusar-sim --example paper_dataset
//! time target/release/examples/paper_dataset DIR 1
//! ```

use std::path::PathBuf;

use lusar_sim::{DatasetOptions, Lab, write_dataset};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: paper_dataset DIR [SEED]")?);
    let seed: u64 = args.next().map_or(Ok(1), |s| s.parse())?;
    let lab = Lab::paper()?;
    let options = DatasetOptions {
        force: true,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let summary = write_dataset(&lab, &out, seed, &options, &mut |_, _, _| {})?;
    println!(
        "wrote {} files ({:.1} MB) in {:.2} s",
        summary.files,
        summary.bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
