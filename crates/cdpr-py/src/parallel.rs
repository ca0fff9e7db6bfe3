//! Splitting a batch of independent rows over the machine's cores (std::thread::scope).
//!
//! Every batch function of the bindings maps input row i to output row i; the outputs are allocated
//! once and cut into disjoint chunks, one per thread, so nothing is copied afterwards. The caller
//! has released the GIL, so these threads never touch Python.

use std::num::NonZeroUsize;

/// Below this many rows per thread the thread start-up (tens of microseconds) outweighs the gain.
pub const MIN_ROWS_PER_THREAD: usize = 4096;

fn threads_for(rows: usize, min_rows: usize) -> usize {
    // available_parallelism honours the CPU affinity (taskset, cgroups).
    let cores = std::thread::available_parallelism().map_or(1, NonZeroUsize::get);
    cores.min(rows / min_rows.max(1)).max(1)
}

/// Output storage that can be cut into disjoint row ranges: a slice, or several slices together.
pub trait Rows: Send + Sized {
    /// Number of rows.
    fn rows(&self) -> usize;
    /// The first `at` rows and the rest.
    fn split(self, at: usize) -> (Self, Self);
}

impl<R: Send> Rows for &mut [R] {
    fn rows(&self) -> usize {
        self.len()
    }
    fn split(self, at: usize) -> (Self, Self) {
        self.split_at_mut(at)
    }
}

/// Calls `f(start, chunk)` on disjoint chunks of `out` covering all rows, on as many threads as pay
/// off. `f` reports a failing row by its absolute index; the error of the lowest index is returned,
/// so the answer does not depend on the number of threads.
pub fn map_chunks<C, E, F>(out: C, min_rows: usize, f: F) -> Result<(), (usize, E)>
where
    C: Rows,
    E: Send,
    F: Fn(usize, C) -> Result<(), (usize, E)> + Sync,
{
    let n = out.rows();
    let threads = threads_for(n, min_rows);
    if threads == 1 {
        return f(0, out);
    }
    let per = n.div_ceil(threads);
    let mut chunks = Vec::with_capacity(threads);
    let mut rest = out;
    let mut start = 0;
    while rest.rows() > per {
        let (head, tail) = rest.split(per);
        chunks.push((start, head));
        start += per;
        rest = tail;
    }
    chunks.push((start, rest));
    let results: Vec<Result<(), (usize, E)>> = std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = chunks.into_iter().map(|(start, c)| s.spawn(move || f(start, c))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))).collect()
    });
    // Chunks are in row order, so the first error found is the one of the lowest index.
    results.into_iter().collect()
}

/// Calls `f(i, &mut out[i])` for every row, in parallel as [`map_chunks`] does.
pub fn map_rows<R, E, F>(out: &mut [R], min_rows: usize, f: F) -> Result<(), (usize, E)>
where
    R: Send,
    E: Send,
    F: Fn(usize, &mut R) -> Result<(), E> + Sync,
{
    map_chunks(out, min_rows, |start, chunk: &mut [R]| {
        for (k, row) in chunk.iter_mut().enumerate() {
            f(start + k, row).map_err(|e| (start + k, e))?;
        }
        Ok(())
    })
}
