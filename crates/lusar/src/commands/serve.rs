//! `lusar serve`: an OpenIGTLink server streaming tracked ultrasound frames (`lusar_ar`), from recorded files or
//! from the virtual lab, at a fixed frame rate, until the recording ends, `--frames`, `--duration` or a signal.
//!
//! Exit codes: 0 done, 1 the stream could not be built or sent, 2 bad usage or bad input (unreadable file, frame
//! counts that differ, an address that cannot be bound).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use lusar_ar::{FrameImage, Server, ServerConfig, StreamFrame, frames_from_records};
use lusar_sim::render::ultrasound::{UsScene, render_us};
use lusar_sim::{Kind, Lab};
use lusar_ultrasound::calibration::UsCalibration;

use crate::cli::ServeArgs;
use crate::failure::{BadInput, Failure, JobFailed};

/// Highest frame rate accepted: far above any ultrasound scanner's, low enough that the pacing is meaningful.
const MAX_FPS: f64 = 1000.0;
/// Most clients accepted by `--max-clients` (each costs two threads).
const MAX_CLIENTS: usize = 256;
/// Longest queue accepted by `--queue`.
const MAX_QUEUE: usize = 1024;
/// How long the end of a run waits for the queues to drain to the clients.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(2);

fn check(args: &ServeArgs) -> anyhow::Result<()> {
    if !(args.fps > 0.0 && args.fps <= MAX_FPS) {
        return Err(anyhow!(
            "--fps must be above 0 and at most {MAX_FPS}, got {}",
            args.fps
        ));
    }
    if !(1..=MAX_CLIENTS).contains(&args.max_clients) {
        return Err(anyhow!(
            "--max-clients must be from 1 to {MAX_CLIENTS}, got {}",
            args.max_clients
        ));
    }
    if !(1..=MAX_QUEUE).contains(&args.queue) {
        return Err(anyhow!(
            "--queue must be from 1 to {MAX_QUEUE}, got {}",
            args.queue
        ));
    }
    if let Some(d) = args.duration
        && !(d > 0.0 && d.is_finite())
    {
        return Err(anyhow!(
            "--duration must be a positive number of seconds, got {d}"
        ));
    }
    if args.frames == Some(0) {
        return Err(anyhow!("--frames must be at least 1"));
    }
    Ok(())
}

/// The recorded set's frames.
fn recorded(args: &ServeArgs) -> Result<Vec<StreamFrame>, Failure> {
    let (Some(track), Some(cal), Some(seq)) = (&args.track, &args.us_calibration, &args.sequence)
    else {
        return Err(Failure::BadInput(anyhow!(
            "--track, --us-calibration and --sequence go together"
        )));
    };
    let track_record = lusar_tracking::read_tracked_sequence(track).bad_input()?;
    let calibration = lusar_ultrasound::read_us_calibration(cal)
        .bad_input()?
        .calibration()
        .map_err(|e| anyhow::Error::new(e).context(cal.display().to_string()))
        .bad_input()?;
    let sequence = lusar_ultrasound::read_sequence(seq).bad_input()?;
    frames_from_records(&track_record, &calibration, &sequence)
        .map_err(|e| {
            anyhow::Error::new(e).context(format!("{} with {}", seq.display(), track.display()))
        })
        .bad_input()
}

/// The virtual lab's reconstruction sweep: rendered ultrasound frames with their true poses (the camera being the
/// left camera of the sweep's rig).
fn virtual_lab(seed: u64) -> Result<Vec<StreamFrame>, Failure> {
    let lab = Lab::paper().job_failed()?;
    let job = lab
        .apparatus
        .jobs
        .iter()
        .find(|j| j.kind == Kind::Reconstruction)
        .ok_or_else(|| Failure::Job(anyhow!("the paper apparatus has no reconstruction part")))?;
    let plan = lab.plan(job, seed).job_failed()?;
    let us = &lab.apparatus.ultrasound;
    let image_to_probe = UsCalibration {
        probe_from_image: lab.probe_from_image,
        spacing_mm: us.spacing_mm,
    }
    .image_to_probe();
    let pinhead = (
        lusar_sim::nwire_phantom::pinhead_centre(&lab.apparatus.phantom),
        lab.apparatus.phantom.pinhead_diameter_mm / 2.0,
    );
    let mut frames = Vec::with_capacity(plan.probe_poses.len());
    for (index, pose) in plan.probe_poses.iter().enumerate() {
        let scene = UsScene {
            phantom: &lab.phantom,
            image_from_phantom: lab.probe_from_image.inverse() * pose.phantom_from_probe.inverse(),
            pinhead: Some(pinhead),
        };
        let image = render_us(
            us,
            &scene,
            lusar_sim::lab::seed_for(plan.seed, &format!("us_{index:02}")),
        )
        .job_failed()?;
        let (Ok(width), Ok(height)) = (u16::try_from(image.width()), u16::try_from(image.height()))
        else {
            return Err(Failure::Job(anyhow!(
                "the virtual lab's frames are too large for OpenIGTLink"
            )));
        };
        frames.push(StreamFrame {
            index,
            reference_from_probe: Some(pose.camera_from_probe.to_homogeneous()),
            image_to_probe,
            image: Some(FrameImage {
                width,
                height,
                sixteen_bit: false,
                pixels: image.data().into(),
            }),
        });
    }
    Ok(frames)
}

/// Runs `lusar serve`.
pub fn run(args: &ServeArgs) -> Result<(), Failure> {
    check(args).bad_input()?;
    let frames = if args.sim {
        virtual_lab(args.seed)?
    } else {
        recorded(args)?
    };
    if frames.is_empty() {
        return Err(Failure::BadInput(anyhow!(
            "the recording has no frame to stream"
        )));
    }
    let addr = SocketAddr::new(args.listen, args.port);
    let server = Server::bind(ServerConfig {
        addr,
        max_clients: args.max_clients,
        queue_frames: args.queue,
        header_version: args.header_version,
        ..ServerConfig::default()
    })
    .map_err(|e| anyhow::Error::new(e).context("--listen/--port"))
    .bad_input()?;
    if !args.listen.is_loopback() {
        eprintln!(
            "lusar serve: warning: listening on {} beyond this machine; OpenIGTLink has no authentication or \
             encryption: every host that reaches this address can read the stream",
            server.local_addr()
        );
    }
    eprintln!(
        "lusar serve: listening on {} (OpenIGTLink header version {}); {} frames at {} frames/s",
        server.local_addr(),
        args.header_version,
        frames.len(),
        args.fps
    );
    let start = Instant::now();
    let deadline = args.duration.map(|d| start + Duration::from_secs_f64(d));
    let limit = match (args.frames, args.repeat) {
        (Some(n), _) => Some(n),
        (None, false) => Some(frames.len() as u64),
        (None, true) => None,
    };
    if args.wait_clients > 0 {
        eprintln!("lusar serve: waiting for {} client(s)", args.wait_clients);
        while server.client_count() < args.wait_clients {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let period = Duration::from_secs_f64(1.0 / args.fps);
    let stream_start = Instant::now();
    let mut sent = 0u64;
    loop {
        if limit.is_some_and(|n| sent >= n) || deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let i = (sent % frames.len() as u64) as usize;
        if !args.repeat && sent >= frames.len() as u64 {
            break;
        }
        server.publish(frames[i].clone()).job_failed()?;
        sent += 1;
        // Absolute schedule: frame k goes out at start + k * period, so the rate does not drift.
        let next = stream_start + period.mul_f64(sent as f64);
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let flushed = server.flush(FLUSH_TIMEOUT);
    let stats = server.stats();
    server.shutdown();
    say!(
        "streamed {} frames in {:.1} s to {} client(s) ({} refused, {} closed for bad input); {} frames dropped \
         from full queues; {} queries answered, {} messages skipped{}",
        stats.frames_published,
        stream_start.elapsed().as_secs_f64(),
        stats.clients_accepted,
        stats.clients_refused,
        stats.clients_dropped_bad_input,
        stats.frames_dropped,
        stats.messages_received,
        stats.messages_skipped,
        if flushed {
            ""
        } else {
            "; some queued frames were not delivered"
        }
    );
    Ok(())
}
