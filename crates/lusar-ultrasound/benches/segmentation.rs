//! Speed of the wire-echo segmentation on PLUS's fCal 1.2 calibration frames (820x616, 3 N patterns).
//!
//! `cargo bench -p lusar-ultrasound --bench segmentation`; the data come through `lusar-testdata` (with `LUSAR_DATA`
//! set a missing file fails; unset and absent, the bench prints SKIP). Target: at least 300 frames/s on one core (under 3.3 ms per frame).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lusar_ultrasound::segmentation::Segmenter;
use lusar_ultrasound::{read_device_set, read_sequence};

/// This thread's CPU time (user + system) in seconds, from `/proc/thread-self/stat` (clock ticks of 1/100 s);
/// `None` off Linux. Unlike criterion's wall-clock figures it does not grow when other processes share the cores.
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15 (1-based).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Segments `frames` round-robin for at least 20 s of CPU time; prints the CPU time per frame.
fn cpu_time_per_frame(name: &str, segmenter: &mut Segmenter, frames: &[&[u8]], w: usize, h: usize) {
    let Some(t0) = thread_cpu_seconds() else {
        return;
    };
    let mut n = 0usize;
    loop {
        for f in frames {
            black_box(segmenter.segment(black_box(f), w, h).unwrap());
        }
        n += frames.len();
        let Some(t) = thread_cpu_seconds() else {
            return;
        };
        if t - t0 >= 20.0 {
            let per = (t - t0) / n as f64;
            println!(
                "{name}: {n} frames, CPU time {:.3} ms/frame = {:.0} frames/s on one core",
                per * 1e3,
                1.0 / per
            );
            return;
        }
    }
}

fn bench(c: &mut Criterion) {
    let Some([device, sequence]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
    ]) else {
        return;
    };
    let device = read_device_set(&device).unwrap();
    let seq = read_sequence(&sequence).unwrap();
    let mut segmenter = Segmenter::new(
        device.segmentation.as_ref().unwrap(),
        device.phantom.as_ref().unwrap(),
    )
    .unwrap();
    let (w, h) = (seq.width(), seq.height());
    let frames: Vec<&[u8]> = seq.frames().map(|f| f.image).collect();
    cpu_time_per_frame("fcal_820x616", &mut segmenter, &frames, w, h);
    let mut group = c.benchmark_group("segmentation");
    group.throughput(Throughput::Elements(1));
    let mut i = 0;
    group.bench_function("fcal_820x616_frame", |b| {
        b.iter(|| {
            let s = segmenter
                .segment(black_box(frames[i % frames.len()]), w, h)
                .unwrap();
            i += 1;
            black_box(s)
        })
    });
    if let Some([device, sequence]) = lusar_testdata::data_files([
        "plus-segmentation/PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml",
        "plus-segmentation/SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha",
    ]) {
        let device = read_device_set(&device).unwrap();
        let seq = read_sequence(&sequence).unwrap();
        let mut segmenter = Segmenter::new(
            device.segmentation.as_ref().unwrap(),
            device.phantom.as_ref().unwrap(),
        )
        .unwrap();
        let (w, h) = (seq.width(), seq.height());
        let frames: Vec<&[u8]> = seq.frames().map(|f| f.image).collect();
        cpu_time_per_frame("vlcus_bmode_640x480", &mut segmenter, &frames, w, h);
        let mut i = 0;
        group.bench_function("vlcus_bmode_640x480_frame", |b| {
            b.iter(|| {
                let s = segmenter
                    .segment(black_box(frames[i % frames.len()]), w, h)
                    .unwrap();
                i += 1;
                black_box(s)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
