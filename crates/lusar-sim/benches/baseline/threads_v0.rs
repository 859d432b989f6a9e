#![allow(dead_code)]
//! Row-parallel loops on scoped threads (no thread-pool dependency): rows are split into contiguous chunks, one per
//! worker; results do not depend on the number of workers (every random draw is seeded per row).

use lusar_sim::Result;

/// Workers used: the machine's parallelism (`LUSAR_SIM_THREADS` overrides it; 1 runs on the calling thread).
pub fn workers() -> usize {
    std::env::var("LUSAR_SIM_THREADS")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Calls `f(row, &mut rows[row])` for every row, in parallel chunks; the first error (in row order) is returned.
pub fn for_each_row_chunk<T: Send, F>(rows: &mut [T], f: F) -> Result<()>
where
    F: Fn(usize, &mut T) -> Result<()> + Sync,
{
    let n = rows.len();
    let k = workers().min(n.max(1));
    if k <= 1 {
        for (i, r) in rows.iter_mut().enumerate() {
            f(i, r)?;
        }
        return Ok(());
    }
    let chunk = n.div_ceil(k);
    let f = &f;
    let results: Vec<Result<()>> = std::thread::scope(|s| {
        let handles: Vec<_> = rows
            .chunks_mut(chunk)
            .enumerate()
            .map(|(c, part)| {
                s.spawn(move || {
                    for (i, r) in part.iter_mut().enumerate() {
                        f(c * chunk + i, r)?;
                    }
                    Ok(())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(lusar_sim::SimError::Encode {
                        what: "render".into(),
                        message: "a worker thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    results.into_iter().collect()
}
