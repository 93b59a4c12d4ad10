//! The worker threads of the sampling planners: how many (argument, environment,
//! cores) and the rayon pool they form. A plan never depends on the count.

use crate::error::{count_within, Error, Result};

/// More worker threads than this is a mistake (each holds a scratch simulator).
pub const MAX_THREADS: usize = 1024;

/// The worker threads to plan with: `requested`, else the `PLASTR_THREADS` environment
/// variable, else the number of cores; checked against 1..=[`MAX_THREADS`].
pub fn threads(requested: Option<usize>) -> Result<usize> {
    let n = match requested {
        Some(n) => n,
        None => match std::env::var("PLASTR_THREADS") {
            Ok(v) => v.trim().parse::<usize>().map_err(|_| Error::BadEnvironment {
                name: "PLASTR_THREADS",
                value: v,
                expected: "a positive integer",
            })?,
            Err(_) => std::thread::available_parallelism().map_or(1, |n| n.get()),
        },
    };
    count_within("threads", n, 1, MAX_THREADS)
}

/// A planner's pool of `threads` rayon workers, checked against 1..=[`MAX_THREADS`].
pub(super) fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    count_within("threads", threads, 1, MAX_THREADS)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("plastr-{i}"))
        .build()
        // the system refused that many threads: as a bad count, which it is here
        .map_err(|_| Error::CountOutOfRange {
            name: "threads",
            value: threads,
            min: 1,
            max: MAX_THREADS,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_outside_the_range_are_refused() {
        assert_eq!(
            threads(Some(0)).unwrap_err().to_string(),
            "threads must lie in 1..=1024, got 0"
        );
        assert!(pool(MAX_THREADS + 1).is_err());
        assert_eq!(pool(3).unwrap().current_num_threads(), 3);
    }
}
