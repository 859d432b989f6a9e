//! Row-parallel loops on rayon's pool (work stealing), so that a loop nested in a parallel loop over frames
//! shares the same workers instead of oversubscribing them. Results do not depend on the number of workers
//! (every random draw is seeded per row or per frame); `RAYON_NUM_THREADS` sets the workers (1: serial).

use rayon::prelude::*;

use crate::error::Result;

/// Calls `f(row, &mut rows[row])` for every row, in parallel; the first error in row order is returned.
pub(crate) fn for_each_row_chunk<T: Send, F>(rows: &mut [T], f: F) -> Result<()>
where
    F: Fn(usize, &mut T) -> Result<()> + Sync,
{
    let results: Vec<Result<()>> = rows
        .par_iter_mut()
        .enumerate()
        .map(|(i, r)| f(i, r))
        .collect();
    results.into_iter().collect()
}
