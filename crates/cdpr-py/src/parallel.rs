//! Splitting a batch of independent rows over the machine's cores (std::thread::scope).
//!
//! Every batch function of the bindings is a map from input row i to output row i; the output is
//! allocated once and cut into disjoint chunks, one per thread, so nothing is copied afterwards.
//! The caller has released the GIL, so these threads never touch Python.

use std::num::NonZeroUsize;

/// Below this many rows per thread the thread start-up (tens of microseconds) outweighs the gain.
pub const MIN_ROWS_PER_THREAD: usize = 4096;

fn threads_for(rows: usize, min_rows: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, NonZeroUsize::get);
    cores.min(rows / min_rows.max(1)).max(1)
}

/// Calls `f(i, &mut out[i])` for every row, on as many threads as pay off. Stops a thread's chunk
/// at its first error; returns the error of the lowest row index, so the answer does not depend on
/// the number of threads.
pub fn map_rows<R, E, F>(out: &mut [R], min_rows: usize, f: F) -> Result<(), (usize, E)>
where
    R: Send,
    E: Send,
    F: Fn(usize, &mut R) -> Result<(), E> + Sync,
{
    let n = out.len();
    let threads = threads_for(n, min_rows);
    let run = |start: usize, chunk: &mut [R]| -> Result<(), (usize, E)> {
        for (k, row) in chunk.iter_mut().enumerate() {
            f(start + k, row).map_err(|e| (start + k, e))?;
        }
        Ok(())
    };
    if threads == 1 {
        return run(0, out);
    }
    let per = n.div_ceil(threads);
    let results: Vec<Result<(), (usize, E)>> = std::thread::scope(|s| {
        let handles: Vec<_> = out
            .chunks_mut(per)
            .enumerate()
            .map(|(c, chunk)| {
                let run = &run;
                s.spawn(move || run(c * per, chunk))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))).collect()
    });
    // Chunks are in row order, so the first error found is the one of the lowest index.
    results.into_iter().collect()
}
