//! Load test on loopback (issue 16): 20 clients at once for `LUSAR_LOAD_SECONDS` (default 3 s; the closing note
//! quotes a 30 s run), 12 receiving, 4 sending garbage and 4 disconnecting in the middle of a message over and over,
//! while the server publishes 560x400 frames at 30 frames/s. Every receiving client gets every frame in order, none
//! is dropped from a queue, and the process's peak memory stays within the queues' bound.

use std::io::Write;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lusar_ar::igtl::{Content, Message, Timestamp};
use lusar_ar::{Server, ServerConfig};

mod common;
use common::{frame, peak_rss_kb, receive_frames};

const RECEIVERS: usize = 12;
const GARBAGE: usize = 4;
const QUITTERS: usize = 4;
const FPS: f64 = 30.0;
const QUEUE_FRAMES: usize = 8;
/// The ultrasound frame.
const WIDTH: u16 = 560;
const HEIGHT: u16 = 400;
/// Memory beyond the queues' bound allowed for the clients' own buffers, threads and the allocator's slack.
const MEMORY_SLACK_KB: u64 = 64 * 1024;

#[test]
fn twenty_clients_some_misbehaving() {
    let seconds: f64 = std::env::var("LUSAR_LOAD_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let frames = (seconds * FPS).round() as usize;
    let clients = RECEIVERS + GARBAGE + QUITTERS;
    let server = Server::bind(ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        max_clients: clients + QUITTERS,
        queue_frames: QUEUE_FRAMES,
        ..ServerConfig::default()
    })
    .unwrap();
    let addr = server.local_addr();
    let before_kb = peak_rss_kb();
    let receivers: Vec<_> = (0..RECEIVERS)
        .map(|_| std::thread::spawn(move || receive_frames(addr, frames)))
        .collect();
    // Every receiver is connected before the rogues start: the server counts all clients, so waiting later could
    // return with a rogue counted and a receiver still connecting, which then misses frame 0 (seen once in CI).
    assert!(server.wait_for_clients(RECEIVERS, Duration::from_secs(10)));
    let stop = Arc::new(AtomicBool::new(false));
    let mut rogues = Vec::new();
    for g in 0..GARBAGE {
        let stop = stop.clone();
        rogues.push(std::thread::spawn(move || {
            let mut sent = 0usize;
            let mut x = 0x9E37_79B9u32.wrapping_add(g as u32);
            while !stop.load(Ordering::Relaxed) {
                let Ok(mut s) = TcpStream::connect(addr) else {
                    continue;
                };
                // xorshift bytes until the server closes the connection
                let mut buf = [0u8; 4096];
                loop {
                    for b in buf.iter_mut() {
                        x ^= x << 13;
                        x ^= x >> 17;
                        x ^= x << 5;
                        *b = x as u8;
                    }
                    if s.write_all(&buf).is_err() || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    sent += buf.len();
                }
            }
            sent
        }));
    }
    for _ in 0..QUITTERS {
        let stop = stop.clone();
        rogues.push(std::thread::spawn(move || {
            let bytes = Message::new("x", Timestamp(0), Content::Get("STATUS".into()))
                .encode()
                .unwrap();
            let mut n = 0usize;
            while !stop.load(Ordering::Relaxed) {
                if let Ok(mut s) = TcpStream::connect(addr) {
                    let _ = s.write_all(&bytes[..30]);
                    n += 1;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            n
        }));
    }
    let period = Duration::from_secs_f64(1.0 / FPS);
    let start = Instant::now();
    for i in 0..frames {
        server.publish(frame(i, WIDTH, HEIGHT)).unwrap();
        if let Some(wait) =
            (start + period.mul_f64((i + 1) as f64)).checked_duration_since(Instant::now())
        {
            std::thread::sleep(wait);
        }
    }
    for r in receivers {
        let got = r.join().unwrap();
        assert_eq!(got.images, frames, "{got:?}");
        assert_eq!(
            got.probe_frames,
            (0..frames).collect::<Vec<_>>(),
            "in order, none lost"
        );
    }
    stop.store(true, Ordering::Relaxed);
    let rogue_work: Vec<usize> = rogues.into_iter().map(|t| t.join().unwrap()).collect();
    let stats = server.stats();
    server.shutdown();
    let frame_kb = (u64::from(WIDTH) * u64::from(HEIGHT) + 1024) / 1024;
    let bound_kb =
        (QUEUE_FRAMES as u64 + 2) * frame_kb * (clients + QUITTERS) as u64 + MEMORY_SLACK_KB;
    let after_kb = peak_rss_kb();
    println!(
        "{seconds} s, {frames} frames of {WIDTH}x{HEIGHT} to {RECEIVERS} receivers; rogues (bytes of garbage, \
         half-messages): {rogue_work:?}; {stats:?}; peak RSS {before_kb:?} kB before, {after_kb:?} kB after \
         (bound {bound_kb} kB above the start)"
    );
    assert_eq!(stats.frames_dropped, 0, "{stats:?}");
    assert!(
        stats.clients_dropped_bad_input >= GARBAGE as u64,
        "{stats:?}"
    );
    if let (Some(a), Some(b)) = (before_kb, after_kb) {
        assert!(
            b - a < bound_kb,
            "peak memory grew by {} kB, bound {bound_kb} kB",
            b - a
        );
    }
}
