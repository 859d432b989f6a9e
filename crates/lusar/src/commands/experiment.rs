//! `lusar experiment paper`: the paper's study on the virtual lab (the library's `lusar_experiments::run_study`),
//! its tables on the terminal and, with `--out`, as Markdown and JSON files.

use std::io::IsTerminal;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lusar_experiments::study::report::{self, Table};
use lusar_experiments::{ExperimentError, StudyConfig, StudyResult, run_study};
use serde::Serialize;

use crate::cli::ExperimentArgs;
use crate::failure::{BadInput, Failure, JobFailed};

/// What `results.json` and `--json` hold.
#[derive(Serialize)]
struct Output<'a> {
    format: &'static str,
    version: u32,
    tables: Vec<Table>,
    result: &'a StudyResult,
}

/// The results file's format name and version.
const FORMAT: &str = "lusar-paper-study";
/// See [`FORMAT`].
const VERSION: u32 = 1;

pub fn run_paper(args: &ExperimentArgs) -> Result<(), Failure> {
    let mut config = match &args.config {
        Some(path) => StudyConfig::read_toml(path).bad_input()?,
        None => StudyConfig::paper(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    let files = ["tables.md", "results.json", "study.toml"];
    if let Some(dir) = &args.out {
        for f in files {
            let p = dir.join(f);
            if p.exists() && !args.force {
                return Err(Failure::BadInput(anyhow!(
                    "{} exists (use --force to replace it)",
                    p.display()
                )));
            }
        }
    }
    let bar = ProgressBar::with_draw_target(
        Some(lusar_experiments::study::STAGES.len() as u64),
        ProgressDrawTarget::stderr(),
    );
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg:>36} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(lusar_experiments::study::STAGES[0]);
    let progress = |_stage: &str, done: usize, _total: usize| {
        bar.set_position(done as u64);
        if let Some(next) = lusar_experiments::study::STAGES.get(done) {
            bar.set_message(*next);
        }
    };
    let result = run_study(&config, &progress);
    bar.finish_and_clear();
    let result = match result {
        Ok(r) => r,
        Err(e @ (ExperimentError::InvalidProtocol(_) | ExperimentError::Config { .. })) => {
            return Err(e).bad_input();
        }
        Err(e) => return Err(e).job_failed(),
    };
    let tables = report::tables(&result).job_failed()?;
    let markdown = report::markdown(&result).job_failed()?;
    let output = Output {
        format: FORMAT,
        version: VERSION,
        tables,
        result: &result,
    };
    let json = serde_json::to_string_pretty(&output)
        .map_err(anyhow::Error::from)
        .job_failed()?;
    if args.json {
        println!("{json}");
    } else {
        print!("{markdown}");
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow!("{}: {e}", dir.display()))
            .job_failed()?;
        let study = config.to_toml().job_failed()?;
        for (name, bytes) in
            files
                .iter()
                .zip([markdown.as_bytes(), json.as_bytes(), study.as_bytes()])
        {
            lusar_io::write_atomic(&dir.join(name), bytes, args.force)
                .map_err(anyhow::Error::from)
                .job_failed()?;
        }
        eprintln!("wrote {} to {}", files.join(", "), dir.display());
    }
    Ok(())
}
