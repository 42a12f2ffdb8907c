//! Host-lent storage: two plain slices, carved into the arrays a simulation needs.
//!
//! A simulation never allocates. Its arrays live in memory the host lends at creation: one slice of
//! `f64` and one of `u32`, each at least as long as the engine's `storage_size(config)` says. A Rust
//! host can pass slices of a `Vec`, an array or a `static`; the C boundary carves one byte buffer.

use crate::Error;

/// How much storage a configuration needs, in elements of each kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StorageSize {
    /// Number of `f64` elements.
    pub floats: usize,
    /// Number of `u32` elements.
    pub words: usize,
}

impl StorageSize {
    /// The size in bytes of both parts laid end to end (floats first, so both stay aligned).
    pub fn bytes(&self) -> usize {
        self.floats * 8 + self.words * 4
    }
}

/// Memory lent by the host for the lifetime `'a` of a simulation.
#[derive(Debug)]
pub struct Storage<'a> {
    /// Floating-point storage; its contents on entry do not matter.
    pub floats: &'a mut [f64],
    /// Integer storage; its contents on entry do not matter.
    pub words: &'a mut [u32],
}

/// Hands out consecutive pieces of a [`Storage`].
pub(crate) struct Carver<'a> {
    floats: &'a mut [f64],
    words: &'a mut [u32],
}

impl<'a> Carver<'a> {
    /// A carver over `storage`, refused if it is smaller than `need`.
    pub(crate) fn new(storage: Storage<'a>, need: StorageSize) -> Result<Self, Error> {
        if storage.floats.len() < need.floats || storage.words.len() < need.words {
            return Err(Error::StorageTooSmall);
        }
        Ok(Carver {
            floats: storage.floats,
            words: storage.words,
        })
    }

    pub(crate) fn floats(&mut self, n: usize) -> &'a mut [f64] {
        let (head, tail) = core::mem::take(&mut self.floats).split_at_mut(n);
        self.floats = tail;
        head
    }

    pub(crate) fn vectors(&mut self, n: usize) -> &'a mut [[f64; 3]] {
        self.floats(3 * n).as_chunks_mut::<3>().0
    }

    pub(crate) fn words(&mut self, n: usize) -> &'a mut [u32] {
        let (head, tail) = core::mem::take(&mut self.words).split_at_mut(n);
        self.words = tail;
        head
    }
}
