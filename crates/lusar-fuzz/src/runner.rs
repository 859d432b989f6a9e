//! A fuzz campaign in this process: iterations `start, start + 1, ...` of one target, each input made by
//! [`Mutator::for_iteration`], run under `catch_unwind`, until a time or iteration budget is spent.
//!
//! What counts as a finding:
//! - **a panic**: caught, its message and location kept with the input (one input per location);
//! - **a hang**: an execution over the hang limit; the watchdog thread prints the iteration and aborts the process,
//!   since a running parser cannot be stopped from outside;
//! - **an abort** (an allocation over the process's address-space limit, a stack overflow): the process dies.
//!
//! The last two kill the process, so the campaign's input is lost with it; the supervisor in `lusar-fuzz` (the
//! binary) runs campaigns in child processes, and when one dies it runs the iterations since the last checkpoint
//! again in careful mode ([`CampaignConfig::careful`]: every input is written to a file before it runs), which
//! leaves the killing input in that file.

use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::mutate::Mutator;
use crate::targets::Target;

/// How long one execution may run before it is called a hang: every seed parses in well under a millisecond,
/// so this is four orders of magnitude above normal, and above any pause a loaded machine adds.
pub const DEFAULT_HANG_LIMIT: Duration = Duration::from_secs(10);

/// Set to an iteration number, the campaign aborts the process just before running that iteration's input: the
/// supervisor's recovery of a killing input is tested with it (`tests/supervisor.rs`).
pub const SELFTEST_ABORT_VAR: &str = "LUSAR_FUZZ_SELFTEST_ABORT_AT";

/// How often the watchdog looks at the running execution.
const WATCHDOG_PERIOD: Duration = Duration::from_millis(50);

/// A campaign's settings.
#[derive(Debug, Clone)]
pub struct CampaignConfig {
    /// The campaign seed: with the iteration number it fixes every input.
    pub seed: u64,
    /// The first iteration.
    pub start: u64,
    /// Stop after this many iterations (`None`: only the time budget).
    pub iterations: Option<u64>,
    /// Stop after this long.
    pub duration: Duration,
    /// Careful mode: write each input to this file before running it.
    pub careful: Option<PathBuf>,
    /// An execution longer than this is a hang (the process aborts).
    pub hang_limit: Duration,
    /// Call the checkpoint callback every this many iterations.
    pub checkpoint_every: u64,
}

impl Default for CampaignConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            start: 0,
            iterations: None,
            duration: Duration::from_secs(10),
            careful: None,
            hang_limit: DEFAULT_HANG_LIMIT,
            checkpoint_every: 1024,
        }
    }
}

/// A panic found by a campaign.
#[derive(Debug, Clone)]
pub struct PanicFinding {
    /// The iteration whose input panicked (the first one, for this location).
    pub iteration: u64,
    /// Where it panicked (`file:line:column`).
    pub location: String,
    /// The panic message.
    pub message: String,
    /// The input.
    pub input: Vec<u8>,
    /// How many inputs panicked at this location.
    pub count: u64,
}

/// What a campaign did.
#[derive(Debug, Clone)]
pub struct CampaignReport {
    /// The target's name.
    pub target: &'static str,
    /// Number of seeds.
    pub seeds: usize,
    /// Executions run.
    pub executions: u64,
    /// The iteration after the last one run.
    pub next_iteration: u64,
    /// Wall time.
    pub elapsed: Duration,
    /// The slowest execution and its iteration.
    pub slowest: (Duration, u64),
    /// Executions whose input a parser accepted (the rest were refused with an error).
    pub accepted: u64,
    /// Panics, one per location.
    pub panics: Vec<PanicFinding>,
}

thread_local! {
    /// Set while this thread runs a target: the panic hook records instead of printing.
    static CAPTURE: RefCell<Option<(String, String)>> = const { RefCell::new(None) };
    static IN_TARGET: RefCell<bool> = const { RefCell::new(false) };
}

fn install_hook() {
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return;
    }
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if IN_TARGET.with(|f| *f.borrow()) {
            let location = info
                .location()
                .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()))
                .unwrap_or_else(|| "unknown".into());
            let message = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(non-text payload)".into());
            CAPTURE.with(|c| *c.borrow_mut() = Some((location, message)));
        } else {
            previous(info);
        }
    }));
}

/// What one execution did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// A parser accepted the input.
    Accepted,
    /// Every parser refused it with an error.
    Refused,
    /// It panicked: where, and the message.
    Panicked(String, String),
}

/// Runs `input` through the target once.
pub fn execute(target: &Target, input: &[u8]) -> Outcome {
    install_hook();
    IN_TARGET.with(|f| *f.borrow_mut() = true);
    let outcome = catch_unwind(AssertUnwindSafe(|| (target.run)(input)));
    IN_TARGET.with(|f| *f.borrow_mut() = false);
    match outcome {
        Ok(true) => Outcome::Accepted,
        Ok(false) => Outcome::Refused,
        Err(_) => {
            let (location, message) = CAPTURE
                .with(|c| c.borrow_mut().take())
                .unwrap_or_else(|| ("unknown".into(), "(no message)".into()));
            Outcome::Panicked(location, message)
        }
    }
}

/// The watchdog: aborts the process when one execution runs past the limit.
struct Watchdog {
    /// Start of the running execution, in microseconds since `epoch`, plus one (0: idle).
    running_since: Arc<AtomicU64>,
    iteration: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    epoch: Instant,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watchdog {
    fn start(target: &'static str, limit: Duration) -> Self {
        let running_since = Arc::new(AtomicU64::new(0));
        let iteration = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let epoch = Instant::now();
        let (r, i, s) = (running_since.clone(), iteration.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("fuzz-watchdog".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    std::thread::sleep(WATCHDOG_PERIOD);
                    let since = r.load(Ordering::Relaxed);
                    if since == 0 {
                        continue;
                    }
                    let now = epoch.elapsed().as_micros() as u64 + 1;
                    if now.saturating_sub(since) > limit.as_micros() as u64 {
                        eprintln!(
                            "lusar-fuzz: HANG: {target} iteration {} ran over {:.1} s",
                            i.load(Ordering::Relaxed),
                            limit.as_secs_f64()
                        );
                        std::process::abort();
                    }
                }
            })
            .ok();
        Self {
            running_since,
            iteration,
            stop,
            epoch,
            thread,
        }
    }

    fn begin(&self, iteration: u64) {
        self.iteration.store(iteration, Ordering::Relaxed);
        let now = self.epoch.elapsed().as_micros() as u64 + 1;
        self.running_since.store(now, Ordering::Relaxed);
    }

    fn end(&self) {
        self.running_since.store(0, Ordering::Relaxed);
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Runs a campaign; `checkpoint(next_iteration)` is called every `checkpoint_every` iterations (and in careful
/// mode before every execution's input is written). Errors: careful mode could not write its file.
pub fn run_campaign(
    target: &'static Target,
    config: &CampaignConfig,
    mut checkpoint: impl FnMut(u64),
) -> std::io::Result<CampaignReport> {
    let seeds = (target.seeds)();
    let watchdog = Watchdog::start(target.name, config.hang_limit);
    let started = Instant::now();
    let mut report = CampaignReport {
        target: target.name,
        seeds: seeds.len(),
        executions: 0,
        next_iteration: config.start,
        elapsed: Duration::ZERO,
        slowest: (Duration::ZERO, config.start),
        accepted: 0,
        panics: Vec::new(),
    };
    let selftest_abort_at = std::env::var(SELFTEST_ABORT_VAR)
        .ok()
        .and_then(|v| v.parse::<u64>().ok());
    let mut iteration = config.start;
    loop {
        if config
            .iterations
            .is_some_and(|n| iteration - config.start >= n)
            || started.elapsed() >= config.duration
        {
            break;
        }
        let input = Mutator::for_iteration(config.seed, iteration, &seeds, target.dictionary)
            .input(target.fix_up);
        if let Some(path) = &config.careful {
            std::fs::write(path, &input)?;
            checkpoint(iteration);
        }
        if selftest_abort_at == Some(iteration) {
            eprintln!(
                "lusar-fuzz: self-test abort at iteration {iteration} ({SELFTEST_ABORT_VAR})"
            );
            std::process::abort();
        }
        watchdog.begin(iteration);
        let t0 = Instant::now();
        let panicked = execute(target, &input);
        let took = t0.elapsed();
        watchdog.end();
        if took > report.slowest.0 {
            report.slowest = (took, iteration);
        }
        if panicked == Outcome::Accepted {
            report.accepted += 1;
        }
        if let Outcome::Panicked(location, message) = panicked {
            match report.panics.iter_mut().find(|p| p.location == location) {
                Some(p) => p.count += 1,
                None => report.panics.push(PanicFinding {
                    iteration,
                    location,
                    message,
                    input,
                    count: 1,
                }),
            }
        }
        report.executions += 1;
        iteration += 1;
        if config.careful.is_none() && iteration.is_multiple_of(config.checkpoint_every.max(1)) {
            checkpoint(iteration);
        }
    }
    report.next_iteration = iteration;
    report.elapsed = started.elapsed();
    Ok(report)
}
