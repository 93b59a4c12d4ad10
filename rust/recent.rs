//! The few values made last, kept in a `static` for the next call that asks for the
//! same: the rays of the cameras in use, the built-in walls an experiment reloads for
//! every job. A small least-recently-used list; the value is made outside the lock,
//! so two threads asking for new keys make theirs at once.

use std::sync::{Mutex, MutexGuard};

pub(crate) struct Recent<K, V> {
    kept: Vec<(K, V)>,
    size: usize,
}

impl<K: PartialEq, V: Clone> Recent<K, V> {
    /// A list that keeps the `size` values used last.
    pub(crate) const fn new(size: usize) -> Self {
        Self { kept: Vec::new(), size }
    }

    /// The value kept for `key`, or the one `make` makes (then kept, the least recently
    /// used dropped if the list is full). An error of `make` is returned, not kept.
    pub(crate) fn get<E>(cache: &Mutex<Self>, key: K, make: impl FnOnce() -> Result<V, E>) -> Result<V, E> {
        if let Some(v) = Self::lock(cache).lookup(&key) {
            return Ok(v);
        }
        let made = make()?;
        let mut held = Self::lock(cache);
        match held.lookup(&key) {
            Some(v) => Ok(v), // another thread made it meanwhile: everyone shares one
            None => {
                if held.kept.len() >= held.size {
                    held.kept.remove(0);
                }
                held.kept.push((key, made.clone()));
                Ok(made)
            }
        }
    }

    // a poisoned lock only means another thread panicked while holding it: the list
    // itself is whole (every change to it is one push or remove)
    fn lock(cache: &Mutex<Self>) -> MutexGuard<'_, Self> {
        cache.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn lookup(&mut self, key: &K) -> Option<V> {
        let i = self.kept.iter().position(|(k, _)| k == key)?;
        let hit = self.kept.remove(i);
        let v = hit.1.clone();
        self.kept.push(hit); // the last used last
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_least_recently_used_is_dropped_and_errors_are_not_kept() {
        static CACHE: Mutex<Recent<u32, u32>> = Mutex::new(Recent::new(2));
        let made = std::cell::Cell::new(0);
        let get = |k: u32| {
            Recent::get(&CACHE, k, || {
                made.set(made.get() + 1);
                Ok::<_, ()>(k * 10)
            })
        };
        assert_eq!((get(1), get(2), get(1)), (Ok(10), Ok(20), Ok(10)));
        assert_eq!(made.get(), 2, "1 was kept");
        assert_eq!(get(3), Ok(30)); // drops 2, used before 1
        assert_eq!((get(1), made.get()), (Ok(10), 3));
        assert_eq!((get(2), made.get()), (Ok(20), 4));
        assert_eq!(Recent::get(&CACHE, 9, || Err("no")), Err("no"));
        assert_eq!(get(9), Ok(90), "the failure was not kept");
    }
}
