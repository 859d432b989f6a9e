//! `lusar-fuzz`: runs fuzz campaigns over lusar's parsers (see the crate documentation).
//!
//! - `lusar-fuzz list`: the targets.
//! - `lusar-fuzz run [--seconds S] [--seed N] [--memory-mb M] [--out DIR] [TARGET...]`: each target for `S` seconds
//!   in child processes under an `M` MiB address-space limit; findings and `summary.md` under `DIR`
//!   (default `target/fuzz`). Exit 1 when anything was found.
//! - `lusar-fuzz replay TARGET FILE...`: runs files through a target (a panic is reported, exit 1).
//! - `lusar-fuzz child ...`: one campaign, as the supervisor runs it (its stdout is the protocol below).
//!
//! The child's stdout: `checkpoint I` (iteration I reached), `panic I COUNT LOCATION` (the input is saved as
//! `DIR/TARGET/panic-I.bin`), and last `done EXECUTIONS NEXT ELAPSED_S SLOWEST_US SLOWEST_I PEAK_RSS_KB SEEDS ACCEPTED`.
//! A child that ends without `done` died (an abort: allocation failure, stack overflow, a hang's watchdog); the
//! supervisor runs the iterations after its last checkpoint again in careful mode, which leaves the input that
//! kills it in a file, saved as `DIR/TARGET/abort-I.bin` with the child's last stderr lines.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use lusar_fuzz::runner::Outcome;
use lusar_fuzz::{CampaignConfig, TARGETS, Target, execute, find, run_campaign};

/// A child's address-space limit when none is given (MiB): far above what parsing a 256 KiB input needs, below
/// the machine's memory, so that an allocation sized by a lying header fails (a finding) instead of swapping.
const DEFAULT_MEMORY_MB: u64 = 4096;

/// Iterations a careful re-run covers after the last checkpoint: two checkpoint intervals.
const CAREFUL_SPAN: u64 = 2048;

#[derive(Parser, Debug)]
#[command(name = "lusar-fuzz", about = "Fuzz campaigns over lusar's parsers")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// List the targets.
    List,
    /// Run campaigns (each target in child processes under a memory limit).
    Run {
        /// Seconds per target.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Campaign seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Address-space limit of each child (MiB).
        #[arg(long, default_value_t = DEFAULT_MEMORY_MB)]
        memory_mb: u64,
        /// Where findings and summary.md go.
        #[arg(long, default_value = "target/fuzz")]
        out: PathBuf,
        /// Targets (default: all).
        targets: Vec<String>,
    },
    /// Run files through a target.
    Replay {
        /// The target.
        target: String,
        /// The files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// One campaign in this process (run by `run`).
    Child {
        /// The target.
        target: String,
        #[arg(long)]
        seed: u64,
        #[arg(long)]
        start: u64,
        #[arg(long)]
        seconds: f64,
        #[arg(long)]
        iterations: Option<u64>,
        #[arg(long)]
        careful: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

fn target(name: &str) -> Result<&'static Target, String> {
    find(name).ok_or_else(|| {
        let names: Vec<_> = TARGETS.iter().map(|t| t.name).collect();
        format!("no target {name:?}; the targets are {}", names.join(", "))
    })
}

fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

#[allow(clippy::too_many_arguments)]
fn child(
    name: &str,
    seed: u64,
    start: u64,
    seconds: f64,
    iterations: Option<u64>,
    careful: Option<PathBuf>,
    out: &Path,
) -> Result<(), String> {
    let t = target(name)?;
    let config = CampaignConfig {
        seed,
        start,
        iterations,
        duration: Duration::from_secs_f64(seconds.max(0.0)),
        careful,
        ..CampaignConfig::default()
    };
    let stdout = std::io::stdout();
    let report = run_campaign(t, &config, |i| {
        let mut o = stdout.lock();
        let _ = writeln!(o, "checkpoint {i}");
        let _ = o.flush();
    })
    .map_err(|e| format!("careful mode: {e}"))?;
    let dir = out.join(t.name);
    for p in &report.panics {
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let file = dir.join(format!("panic-{}.bin", p.iteration));
        std::fs::write(&file, &p.input).map_err(|e| format!("{}: {e}", file.display()))?;
        let note = dir.join(format!("panic-{}.txt", p.iteration));
        let text = format!(
            "{}\n{}\n({} inputs panicked here)\n",
            p.location, p.message, p.count
        );
        std::fs::write(&note, text).map_err(|e| format!("{}: {e}", note.display()))?;
        println!("panic {} {} {}", p.iteration, p.count, p.location);
    }
    println!(
        "done {} {} {:.3} {} {} {} {} {}",
        report.executions,
        report.next_iteration,
        report.elapsed.as_secs_f64(),
        report.slowest.0.as_micros(),
        report.slowest.1,
        peak_rss_kb(),
        report.seeds,
        report.accepted
    );
    Ok(())
}

/// What one child run printed.
#[derive(Debug, Default)]
struct ChildRun {
    last_checkpoint: Option<u64>,
    panics: Vec<String>,
    done: Option<Vec<String>>,
    stderr_tail: String,
    status: String,
}

fn spawn_child(exe: &Path, memory_mb: u64, args: &[String]) -> Result<ChildRun, String> {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg("ulimit -v \"$1\" && shift && exec \"$@\"")
        .arg("sh")
        .arg((memory_mb * 1024).to_string())
        .arg(exe)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut proc = cmd
        .spawn()
        .map_err(|e| format!("cannot start a child: {e}"))?;
    let stderr = proc.stderr.take();
    let err_thread = std::thread::spawn(move || {
        let mut lines: Vec<String> = Vec::new();
        if let Some(e) = stderr {
            for l in BufReader::new(e).lines().map_while(Result::ok) {
                lines.push(l);
                if lines.len() > 20 {
                    lines.remove(0);
                }
            }
        }
        lines.join("\n")
    });
    let mut run = ChildRun::default();
    if let Some(o) = proc.stdout.take() {
        for line in BufReader::new(o).lines().map_while(Result::ok) {
            let words: Vec<String> = line.split_whitespace().map(String::from).collect();
            match words.first().map(String::as_str) {
                Some("checkpoint") => {
                    run.last_checkpoint = words.get(1).and_then(|w| w.parse().ok())
                }
                Some("panic") => run.panics.push(line.clone()),
                Some("done") => run.done = Some(words[1..].to_vec()),
                _ => {}
            }
        }
    }
    let status = proc
        .wait()
        .map_err(|e| format!("waiting for a child: {e}"))?;
    run.stderr_tail = err_thread.join().unwrap_or_default();
    run.status = format!("{status}");
    Ok(run)
}

/// One target's totals.
#[derive(Debug, Default)]
struct Totals {
    executions: u64,
    seconds: f64,
    seeds: String,
    panics: Vec<String>,
    aborts: Vec<String>,
    slowest_us: u64,
    peak_rss_kb: u64,
    accepted: u64,
}

fn supervise(
    exe: &Path,
    t: &'static Target,
    seed: u64,
    seconds: f64,
    memory_mb: u64,
    out: &Path,
) -> Result<Totals, String> {
    let started = Instant::now();
    let mut totals = Totals::default();
    let mut start = 0u64;
    let out_s = out.display().to_string();
    let dir = out.join(t.name);
    loop {
        let left = seconds - started.elapsed().as_secs_f64();
        if left <= 0.0 {
            break;
        }
        let args: Vec<String> = vec![
            "child".into(),
            t.name.into(),
            "--seed".into(),
            seed.to_string(),
            "--start".into(),
            start.to_string(),
            "--seconds".into(),
            format!("{left:.3}"),
            "--out".into(),
            out_s.clone(),
        ];
        let run = spawn_child(exe, memory_mb, &args)?;
        totals.panics.extend(run.panics.iter().cloned());
        if let Some(d) = run.done {
            let n = |i: usize| d.get(i).and_then(|w| w.parse::<u64>().ok()).unwrap_or(0);
            totals.executions += n(0);
            totals.slowest_us = totals.slowest_us.max(n(3));
            totals.peak_rss_kb = totals.peak_rss_kb.max(n(5));
            totals.seeds = d.get(6).cloned().unwrap_or_default();
            totals.accepted += n(7);
            break;
        }
        // The child died: find the input again, carefully, from its last checkpoint.
        let from = run.last_checkpoint.unwrap_or(start);
        totals.executions += from - start;
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let careful = dir.join("careful-input.bin");
        let args: Vec<String> = vec![
            "child".into(),
            t.name.into(),
            "--seed".into(),
            seed.to_string(),
            "--start".into(),
            from.to_string(),
            "--seconds".into(),
            "600".into(),
            "--iterations".into(),
            CAREFUL_SPAN.to_string(),
            "--careful".into(),
            careful.display().to_string(),
            "--out".into(),
            out_s.clone(),
        ];
        let again = spawn_child(exe, memory_mb, &args)?;
        let died_at = again.last_checkpoint.unwrap_or(from);
        if again.done.is_some() {
            totals.aborts.push(format!(
                "a child died ({}) after iteration {from} but the careful re-run of {CAREFUL_SPAN} iterations did not: {}",
                run.status,
                run.stderr_tail.lines().last().unwrap_or("")
            ));
            start = from + CAREFUL_SPAN;
        } else if !careful.exists() {
            return Err(format!(
                "a child ended without a report ({}), and so did its careful re-run, before any input: {}",
                run.status,
                again.stderr_tail.lines().last().unwrap_or("no message")
            ));
        } else {
            let keep = dir.join(format!("abort-{died_at}.bin"));
            std::fs::rename(&careful, &keep).map_err(|e| format!("{}: {e}", keep.display()))?;
            let note = dir.join(format!("abort-{died_at}.txt"));
            std::fs::write(&note, format!("{}\n{}\n", again.status, again.stderr_tail))
                .map_err(|e| format!("{}: {e}", note.display()))?;
            totals.aborts.push(format!(
                "iteration {died_at}: {} ({}), input {}",
                again.stderr_tail.lines().last().unwrap_or("no message"),
                again.status,
                keep.display()
            ));
            totals.executions += died_at - from + 1;
            start = died_at + 1;
        }
    }
    totals.seconds = started.elapsed().as_secs_f64();
    Ok(totals)
}

fn run(
    seconds: f64,
    seed: u64,
    memory_mb: u64,
    out: &Path,
    names: &[String],
) -> Result<bool, String> {
    let chosen: Vec<&'static Target> = if names.is_empty() {
        TARGETS.iter().collect()
    } else {
        names.iter().map(|n| target(n)).collect::<Result<_, _>>()?
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // Found once: a binary replaced on disk mid-campaign would otherwise be found as "(deleted)".
    let exe = std::env::current_exe().map_err(|e| format!("cannot find lusar-fuzz itself: {e}"))?;
    let mut table = String::from(
        "| target | seconds | executions | per second | accepted | seeds | panics | aborts | slowest (ms) | peak RSS (MB) |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    let mut clean = true;
    for t in chosen {
        eprintln!("lusar-fuzz: {} for {seconds} s ...", t.name);
        let r = supervise(&exe, t, seed, seconds, memory_mb, out)?;
        let row = format!(
            "| {} | {:.0} | {} | {:.0} | {:.1} % | {} | {} | {} | {:.1} | {:.1} |\n",
            t.name,
            r.seconds,
            r.executions,
            r.executions as f64 / r.seconds.max(1e-9),
            100.0 * r.accepted as f64 / r.executions.max(1) as f64,
            r.seeds,
            r.panics.len(),
            r.aborts.len(),
            r.slowest_us as f64 / 1000.0,
            r.peak_rss_kb as f64 / 1024.0
        );
        eprint!("{row}");
        for f in r.panics.iter().chain(&r.aborts) {
            eprintln!("  {}: {f}", t.name);
            table.push_str(&format!("\n- {}: {f}\n", t.name));
            clean = false;
        }
        table.push_str(&row);
        // Written after every target, so a long run shows its progress and keeps what it did if stopped.
        let summary = out.join("summary.md");
        let text = format!(
            "# lusar-fuzz campaign (seed {seed}, {seconds} s per target, {memory_mb} MiB per child)\n\n{table}"
        );
        let tmp = out.join(".summary.md.tmp");
        std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &summary).map_err(|e| format!("{}: {e}", summary.display()))?;
    }
    print!("{table}");
    Ok(clean)
}

fn replay(name: &str, files: &[PathBuf]) -> Result<bool, String> {
    let t = target(name)?;
    let mut clean = true;
    for f in files {
        let bytes = std::fs::read(f).map_err(|e| format!("{}: {e}", f.display()))?;
        match execute(t, &bytes) {
            Outcome::Accepted => println!("{}: accepted", f.display()),
            Outcome::Refused => println!("{}: refused with an error", f.display()),
            Outcome::Panicked(location, message) => {
                println!("{}: PANIC at {location}: {message}", f.display());
                clean = false;
            }
        }
    }
    Ok(clean)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Cmd::List => {
            for t in TARGETS {
                println!("{:<18} {}", t.name, t.about);
            }
            Ok(true)
        }
        Cmd::Run {
            seconds,
            seed,
            memory_mb,
            out,
            targets,
        } => run(seconds, seed, memory_mb, &out, &targets),
        Cmd::Replay { target, files } => replay(&target, &files),
        Cmd::Child {
            target,
            seed,
            start,
            seconds,
            iterations,
            careful,
            out,
        } => child(&target, seed, start, seconds, iterations, careful, &out).map(|()| true),
    };
    match outcome {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("lusar-fuzz: error: {e}");
            ExitCode::from(2)
        }
    }
}
