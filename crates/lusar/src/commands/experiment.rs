//! `lusar experiment paper`: the paper's study on the virtual lab (the library's `lusar_experiments::run_study`),
//! its tables on the terminal and, with `--out`, as Markdown and JSON files.

use std::io::IsTerminal;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lusar_experiments::study::budget::{BudgetColumn, error_budget};
use lusar_experiments::study::plots;
use lusar_experiments::study::report::{self, Table};
use lusar_experiments::study::trials::{TrialsResult, run_trials};
use lusar_experiments::{ExperimentError, StudyConfig, StudyResult, run_study};
use lusar_plot::RgbImage;
use serde::Serialize;

use crate::cli::ExperimentArgs;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::Outputs;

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
const VERSION: u32 = 2;

pub fn run_paper(args: &ExperimentArgs) -> Result<(), Failure> {
    let mut config = match &args.config {
        Some(path) => StudyConfig::read_toml(path).bad_input()?,
        None => StudyConfig::paper(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(path) = &args.apparatus {
        config.apparatus = lusar_sim::Apparatus::read_toml(path).bad_input()?;
        config.validate().bad_input()?;
    }
    let files = ["tables.md", "results.json", "study.toml"];
    if let Some(dir) = &args.out {
        // Before the study runs (minutes): a `--out` that is a file, or under one, is refused now.
        crate::io::check_folder_to_create(dir).bad_input()?;
        for f in files.iter().chain(&plots::FILE_NAMES) {
            let p = dir.join(f);
            if p.exists() && !args.force {
                return Err(Failure::BadInput(anyhow!(
                    "{} exists (use --force to replace it)",
                    p.display()
                )));
            }
        }
    }
    match args.trials {
        Some(n) if args.budget => budget(args, &config, n, &files),
        Some(n) => trials(args, &config, n, &files),
        None => one(args, &config, &files),
    }
}

fn bar(len: usize) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg:>36} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn study_failure(e: ExperimentError) -> Failure {
    match e {
        e @ (ExperimentError::InvalidProtocol(_) | ExperimentError::Config { .. }) => {
            Failure::BadInput(anyhow::Error::from(e))
        }
        e => Failure::Job(anyhow::Error::from(e)),
    }
}

/// Writes the three files and the figures into `--out` (each atomically). All are planned first; a write that
/// fails (a full disk, a read-only folder) removes the ones this run already wrote, so `--out` keeps either the
/// whole result or none of it.
fn write_out(
    args: &ExperimentArgs,
    config: &StudyConfig,
    files: &[&str; 3],
    markdown: &str,
    json: &str,
    images: &[(String, RgbImage)],
) -> Result<(), Failure> {
    let Some(dir) = &args.out else {
        return Ok(());
    };
    let mut outputs = Outputs::new(args.force);
    for name in files
        .iter()
        .copied()
        .chain(images.iter().map(|(n, _)| n.as_str()))
    {
        outputs
            .file_in_new_folder(&dir.join(name), name)
            .bad_input()?;
    }
    outputs.create_folder(dir).bad_input()?;
    let study = config.to_toml().job_failed()?;
    for (name, bytes) in files
        .iter()
        .zip([markdown.as_bytes(), json.as_bytes(), study.as_bytes()])
    {
        let path = dir.join(name);
        lusar_io::write_atomic(&path, bytes, args.force)
            .map_err(anyhow::Error::from)
            .bad_input()?;
        outputs.wrote(&path);
    }
    for (name, image) in images {
        let path = dir.join(name);
        lusar_plot::write_png(&path, image, args.force)
            .map_err(anyhow::Error::from)
            .bad_input()?;
        outputs.wrote(&path);
    }
    outputs.keep();
    let pngs: Vec<&str> = images.iter().map(|(n, _)| n.as_str()).collect();
    eprintln!(
        "wrote {} and {} to {}",
        files.join(", "),
        pngs.join(", "),
        dir.display()
    );
    Ok(())
}

/// Prints the result (Markdown, or JSON with `--json`) and writes it with its figures into `--out`.
fn finish(
    args: &ExperimentArgs,
    config: &StudyConfig,
    files: &[&str; 3],
    markdown: &str,
    output: &impl Serialize,
    images: impl FnOnce() -> Result<Vec<(String, RgbImage)>, Failure>,
) -> Result<(), Failure> {
    let json = serde_json::to_string_pretty(output)
        .map_err(anyhow::Error::from)
        .job_failed()?;
    let images = if args.out.is_some() {
        images()?
    } else {
        vec![]
    };
    // The files first: a closed stdout ends the process quietly (`say!`), and must not lose them.
    write_out(args, config, files, markdown, &json, &images)?;
    if args.json {
        say!("{json}");
    } else {
        say!("{}", markdown.strip_suffix('\n').unwrap_or(markdown));
    }
    Ok(())
}

/// Runs `job` under a progress bar of `len` steps (`job` gets the bar's position setter).
fn with_bar<T>(
    len: usize,
    message: &'static str,
    job: impl FnOnce(&(dyn Fn(usize, usize) + Sync)) -> lusar_experiments::Result<T>,
) -> Result<T, Failure> {
    let bar = bar(len);
    bar.set_message(message);
    let progress = |done: usize, _n: usize| bar.set_position(done as u64);
    let result = job(&progress);
    bar.finish_and_clear();
    result.map_err(study_failure)
}

fn one(args: &ExperimentArgs, config: &StudyConfig, files: &[&str; 3]) -> Result<(), Failure> {
    let stages = lusar_experiments::study::STAGES;
    let bar = bar(stages.len());
    bar.set_message(stages[0]);
    let progress = |_stage: &str, done: usize, _total: usize| {
        bar.set_position(done as u64);
        if let Some(next) = stages.get(done) {
            bar.set_message(*next);
        }
    };
    let result = run_study(config, &progress);
    bar.finish_and_clear();
    let result = result.map_err(study_failure)?;
    let output = Output {
        format: FORMAT,
        version: VERSION,
        tables: report::tables(&result).job_failed()?,
        result: &result,
    };
    let markdown = report::markdown(&result).job_failed()?;
    finish(args, config, files, &markdown, &output, || {
        plots::study_plots(&result).job_failed()
    })
}

/// What `results.json` and `--json` hold with `--trials`.
#[derive(Serialize)]
struct TrialsOutput<'a> {
    format: &'static str,
    version: u32,
    trials: &'a TrialsResult,
}

/// The trials file's format name.
const TRIALS_FORMAT: &str = "lusar-paper-study-trials";

fn at_least_one(n: usize) -> Result<(), Failure> {
    if n == 0 {
        return Err(Failure::BadInput(anyhow!("--trials must be at least 1")));
    }
    Ok(())
}

fn trials(
    args: &ExperimentArgs,
    config: &StudyConfig,
    n: usize,
    files: &[&str; 3],
) -> Result<(), Failure> {
    at_least_one(n)?;
    let result = with_bar(n, "trials", |p| run_trials(config, n, p))?;
    let output = TrialsOutput {
        format: TRIALS_FORMAT,
        version: VERSION,
        trials: &result,
    };
    let markdown = report::trials_markdown(&result);
    finish(args, config, files, &markdown, &output, || {
        plots::trial_plots(&result).job_failed()
    })
}

/// What `results.json` and `--json` hold with `--budget`.
#[derive(Serialize)]
struct BudgetOutput<'a> {
    format: &'static str,
    version: u32,
    trials_per_column: usize,
    columns: &'a [BudgetColumn],
}

/// The budget file's format name.
const BUDGET_FORMAT: &str = "lusar-paper-study-budget";

fn budget(
    args: &ExperimentArgs,
    config: &StudyConfig,
    n: usize,
    files: &[&str; 3],
) -> Result<(), Failure> {
    at_least_one(n)?;
    let columns = lusar_experiments::study::budget::sources(&config.errors).len();
    let result = with_bar(columns, "error budget", |p| error_budget(config, n, p))?;
    let markdown = format!(
        "# Error budget ({n} trials per column; seeds {}..)\n\n{}",
        config.seed,
        report::budget_markdown(&result)
    );
    let output = BudgetOutput {
        format: BUDGET_FORMAT,
        version: VERSION,
        trials_per_column: n,
        columns: &result,
    };
    finish(args, config, files, &markdown, &output, || Ok(vec![]))
}
