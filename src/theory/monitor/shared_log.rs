//! An append-only list whose clones share what they both hold: full chunks sit behind an `Arc`,
//! so a snapshot of a long run (issue 30) copies a pointer per chunk and the last chunk only,
//! not every sample since the start.

use std::sync::Arc;

/// Elements per shared chunk (2 s of Experiment 1's steps).
const CHUNK: usize = 256;

/// The list.
#[derive(Debug, Clone)]
pub struct SharedLog<T> {
    chunks: Vec<Arc<[T]>>,
    tail: Vec<T>,
}

impl<T> Default for SharedLog<T> {
    fn default() -> Self {
        Self {
            chunks: Vec::new(),
            tail: Vec::new(),
        }
    }
}

impl<T> SharedLog<T> {
    /// Append `value`.
    pub fn push(&mut self, value: T) {
        self.tail.push(value);
        if self.tail.len() == CHUNK {
            let full = std::mem::replace(&mut self.tail, Vec::with_capacity(CHUNK));
            self.chunks.push(Arc::from(full));
        }
    }

    /// How many it holds.
    pub fn len(&self) -> usize {
        self.chunks.len() * CHUNK + self.tail.len()
    }

    /// The `index`-th, if it holds that many.
    pub fn get(&self, index: usize) -> Option<&T> {
        match self.chunks.get(index / CHUNK) {
            Some(chunk) => chunk.get(index % CHUNK),
            None => self.tail.get(index - self.chunks.len() * CHUNK),
        }
    }

    /// Every element in order, from the `first`-th on.
    pub fn iter_from(&self, first: usize) -> impl DoubleEndedIterator<Item = &T> {
        let slices: Vec<&[T]> = self
            .chunks
            .iter()
            .map(|chunk| &chunk[..])
            .chain(std::iter::once(&self.tail[..]))
            .collect();
        let offset = first % CHUNK;
        slices
            .into_iter()
            .skip(first / CHUNK)
            .enumerate()
            .flat_map(move |(k, slice)| match k {
                0 => slice.get(offset..).unwrap_or(&[]),
                _ => slice,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_reads_as_the_vec_it_stands_for_and_its_clones_share_the_full_chunks() {
        let mut log = SharedLog::default();
        let mut vec = Vec::new();
        for k in 0..(3 * CHUNK + 17) {
            log.push(k);
            vec.push(k);
        }
        assert_eq!(log.len(), vec.len());
        assert_eq!(log.iter_from(0).copied().collect::<Vec<_>>(), vec);
        let from = 2 * CHUNK - 3;
        assert_eq!(
            log.iter_from(from).copied().collect::<Vec<_>>(),
            vec[from..]
        );
        let backwards: Vec<usize> = vec[from..].iter().rev().copied().collect();
        assert_eq!(
            log.iter_from(from).rev().copied().collect::<Vec<_>>(),
            backwards
        );
        assert_eq!(log.get(CHUNK + 5), Some(&(CHUNK + 5)));
        assert_eq!(log.get(3 * CHUNK + 16), Some(&(3 * CHUNK + 16)));
        assert_eq!(log.get(3 * CHUNK + 17), None);
        let copy = log.clone();
        assert!(Arc::ptr_eq(&copy.chunks[0], &log.chunks[0]));
        log.push(0);
        assert_eq!(
            copy.len() + 1,
            log.len(),
            "a clone is not changed by a later push"
        );
    }
}
