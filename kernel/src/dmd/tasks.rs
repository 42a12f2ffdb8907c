//! Parallel work inside one simulation: the host's executor runs the parts of a step.
//!
//! The kernel owns no threads. Each phase of a DMD step (the first half kick and drift; the
//! contact law over the pairs and the floor; the gather of the forces and the second half kick)
//! is cut into [`PARTS`] parts by particle range (of at least [`MIN_PART`] particles, so a small
//! bed has fewer parts: the empty ones are not made), a cut fixed by the kernel whatever the
//! number of workers. A part writes only its own outputs (its particles' entries, its range of
//! contact slots) and reads only what no part of the same phase writes, so parts cannot race;
//! with safe Rust the outputs are disjoint `&mut` chunks, so a race could not even compile. Every
//! sum is taken in one fixed order (docs/model.md §2: a particle's pair contacts by ascending lower
//! index, then its own partners ascending, then the floor), so any executor, any number of
//! workers, and any split of the parts among them gives the same bits as [`Serial`].
//!
//! An [`Executor`] gets the parts of a phase as a slice and must see that [`run`] is called on
//! disjoint sub-slices covering it, on whatever threads, then return when all have returned
//! (Box2D v3's enqueue/finish contract). A part runs at most once: running a sub-slice again does
//! nothing. A part left unrun is detected after the phase, and the step is then refused with
//! [`crate::Error::InvalidArgument`], the simulation left as it was.

use super::integrate::Batch;

/// Parts each phase of a step is cut into (by particle range), at most. Fixed: the results do not
/// depend on it, nor on how an executor groups the parts.
pub const PARTS: usize = 64;

/// Scratch a thread running a group of parts keeps across them: the contact batch, made on first
/// use (one per group, not one per part).
pub(crate) struct Scratch {
    batch: Option<Batch>,
}

impl Scratch {
    /// The contact batch, zeroed when first asked for.
    pub(crate) fn batch(&mut self) -> &mut Batch {
        self.batch.get_or_insert_with(Batch::new)
    }
}

type Task<'p> = dyn FnMut(&mut Scratch) + Send + 'p;

/// One part of a phase of a step, to be run once by [`run`]. `Send`, so an executor can hand it to
/// another thread; it borrows the simulation only for the phase.
pub struct Part<'p> {
    task: Option<&'p mut Task<'p>>,
}

impl<'p> Part<'p> {
    pub(crate) fn new(task: &'p mut Task<'p>) -> Self {
        Part { task: Some(task) }
    }

    /// Whether this part has run.
    pub fn done(&self) -> bool {
        self.task.is_none()
    }
}

impl core::fmt::Debug for Part<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Part").field("done", &self.done()).finish()
    }
}

/// Runs `parts` on the calling thread, in order, each at most once (a part already run is
/// skipped), with one scratch for them all. An executor calls this on disjoint sub-slices.
pub fn run(parts: &mut [Part<'_>]) {
    let mut scratch = Scratch { batch: None };
    for part in parts {
        if let Some(task) = part.task.take() {
            task(&mut scratch);
        }
    }
}

/// What runs the parts of a step: the host's task system.
///
/// [`Executor::run`] must call [`run`] on disjoint sub-slices of `parts` that together cover it
/// (on any threads, in any order, at the same time or not) and return only when all those calls
/// have returned. Grouping consecutive parts into a few sub-slices (one per worker) is cheapest:
/// each call sets up its scratch once.
pub trait Executor {
    /// Runs every part of `parts` (see the trait), returning when all are done.
    fn run(&mut self, parts: &mut [Part<'_>]);
}

/// The default executor: every part on the calling thread, in order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Executor for Serial {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        run(parts);
    }
}

impl<E: Executor + ?Sized> Executor for &mut E {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        (**self).run(parts);
    }
}

/// The fewest particles a part gets (the last non-empty one may have fewer): a part has a fixed
/// cost (its set-up, the contact batch evaluated at its end half empty), so a small bed is cut
/// into fewer, fuller parts, the others left empty.
pub const MIN_PART: usize = 32;

/// First particle of part `p` of `n` (`p` in 0..=PARTS): `n` cut into [`PARTS`] ranges of
/// ⌈n / PARTS⌉ particles, at least [`MIN_PART`] (the last ones shorter or empty).
#[inline]
pub(crate) fn bound(n: usize, p: usize) -> usize {
    // n ≤ 2²⁴ and p ≤ 64: no overflow.
    (p * n.div_ceil(PARTS).max(MIN_PART)).min(n)
}

/// `s` cut into the parts' chunks, part p getting the entries of particles
/// `bound(n, p) .. bound(n, p + 1)`, `stride` entries per particle (`s` holds at least
/// `n · stride`; anything beyond is in no chunk), cut as the parts are made (no array of all
/// the chunks is built and moved).
pub(crate) fn cuts<T>(s: &mut [T], n: usize, stride: usize) -> impl Iterator<Item = &mut [T]> {
    cuts_at(s, move |p| bound(n, p) * stride)
}

/// `s` cut into the parts' chunks at the given boundaries: part p gets `s[at(p) .. at(p + 1)]`
/// (`at` non-decreasing from `at(0) = 0`, `at(PARTS)` at most `s.len()`), cut as it goes.
pub(crate) fn cuts_at<T>(
    mut s: &mut [T],
    at: impl Fn(usize) -> usize,
) -> impl Iterator<Item = &mut [T]> {
    (0..PARTS).map(move |p| {
        let len = at(p + 1) - at(p);
        let (head, tail) = core::mem::take(&mut s).split_at_mut(len);
        s = tail;
        head
    })
}

/// Parts that hold particles in a bed of `n` (the later ones would be empty: they are not
/// made, so a small bed's phase is one or a few parts, not [`PARTS`]).
#[inline]
pub(crate) fn used(n: usize) -> usize {
    n.div_ceil(n.div_ceil(PARTS).max(MIN_PART))
}

/// The parts' items of a phase (at most [`PARTS`]).
pub(crate) type Items<T> = heapless::Vec<T, PARTS>;

/// Runs `f` on every item (one per part, at most [`PARTS`]) through `exec`.
///
/// # Errors
/// [`crate::Error::InvalidArgument`] if the executor returned with a part not run.
pub(crate) fn phase<T: Send>(
    exec: &mut dyn Executor,
    items: &mut [T],
    f: impl Fn(&mut T, &mut Scratch) + Sync,
) -> Result<(), crate::Error> {
    let f = &f;
    // At most PARTS items, so neither collect can overflow.
    let mut tasks: Items<_> = items
        .iter_mut()
        .map(|t| move |s: &mut Scratch| f(t, s))
        .collect();
    let mut parts: Items<Part<'_>> = tasks
        .iter_mut()
        .map(|t| Part::new(t as &mut Task<'_>))
        .collect();
    exec.run(&mut parts);
    if parts.iter().all(Part::done) {
        Ok(())
    } else {
        Err(crate::Error::InvalidArgument)
    }
}
