//! Row-parallel loops that can be switched to serial: the output is identical either
//! way (every row is a pure function of its index), and the serial path allocates
//! nothing (rayon's job injection may allocate now and then), for allocation-counting
//! frame-loop tests.

use rayon::prelude::*;

/// Calls `f(row_index, row)` for every `width`-long row of `data`, on rayon's pool if
/// `parallel`. Rows are the work unit: a 1024-px row is ~10 µs of rendering, well
/// above rayon's per-task overhead.
pub fn for_rows<T, F>(data: &mut [T], width: usize, parallel: bool, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    if parallel {
        data.par_chunks_mut(width)
            .enumerate()
            .for_each(|(i, r)| f(i, r));
    } else {
        data.chunks_mut(width)
            .enumerate()
            .for_each(|(i, r)| f(i, r));
    }
}
