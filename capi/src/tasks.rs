//! The host's task system as the kernel's executor (`tapsim_dmd_set_tasks`, the Box2D v3 shape):
//! each phase of a DMD step is handed to the host as one task of ≤ `TAPSIM_DMD_PARTS` items by its
//! enqueue callback; the host calls the task function on disjoint ranges of items that cover
//! them, on any of its threads, and the finish callback waits for them all.

use core::ffi::c_void;
use core::sync::atomic::{AtomicBool, Ordering};

use tapsim_kernel::dmd::tasks::{self, Executor, Part};

use crate::ptr;

/// The function a host calls to run items `begin .. end` of a task (0 ≤ begin ≤ end ≤ the task's
/// item count), passing back the `task_context` it was given with the task. Ranges given to
/// calls that run at the same time must not overlap; together the calls must cover every item
/// before the finish callback returns. Running an item a second time does nothing.
pub type tapsim_task_fn =
    Option<unsafe extern "C" fn(begin: u32, end: u32, task_context: *mut c_void)>;

/// The host's enqueue callback: start running `task` over `items` items (on its threads, in
/// ranges of at least `min_range` items where it can), and return a handle that the finish
/// callback will get, or NULL if it already ran every item before returning (the finish callback
/// is then not called). `user` is the pointer given to `tapsim_dmd_set_tasks`, untouched.
pub type tapsim_enqueue_fn = Option<
    unsafe extern "C" fn(
        task: tapsim_task_fn,
        items: u32,
        min_range: u32,
        task_context: *mut c_void,
        user: *mut c_void,
    ) -> *mut c_void,
>;

/// The host's finish callback: return once every item of the task behind `handle` (returned by
/// the enqueue callback) has run. `user` as for the enqueue callback.
pub type tapsim_finish_fn = Option<unsafe extern "C" fn(handle: *mut c_void, user: *mut c_void)>;

/// The task system a DMD simulation's steps run on, or none (every part on the calling thread).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tasks {
    pub(crate) enqueue: tapsim_enqueue_fn,
    pub(crate) finish: tapsim_finish_fn,
    pub(crate) user: *mut c_void,
    pub(crate) workers: u32,
}

impl Tasks {
    /// No task system.
    pub(crate) const NONE: Tasks = Tasks {
        enqueue: None,
        finish: None,
        user: core::ptr::null_mut(),
        workers: 1,
    };

    /// Whether a task system is set.
    pub(crate) fn set(&self) -> bool {
        self.enqueue.is_some()
    }
}

/// What a task's items point at: the parts of one phase, while `Executor::run` waits for them.
struct Context<'p, 'q> {
    parts: *mut Part<'p>,
    len: usize,
    /// A part panicked (the step is then abandoned and the simulation poisoned).
    panicked: AtomicBool,
    _parts: core::marker::PhantomData<&'q mut [Part<'p>]>,
}

/// Runs items `begin .. end` of the task whose context is `context`.
///
/// # Safety
/// `context` is the `task_context` the enqueue callback was given, its task not finished yet, and
/// no other call running at the same time has a range overlapping this one.
unsafe extern "C" fn run_items(begin: u32, end: u32, context: *mut c_void) {
    if context.is_null() {
        return;
    }
    // SAFETY: the contract: the context outlives the task, and is only read here.
    let ctx = unsafe { ptr::from_context::<Context<'_, '_>>(context) };
    // SAFETY: the contract says no running call overlaps this range, so this is the only
    // reference to those parts. An empty or out-of-range one is nothing: those parts stay unrun
    // and the kernel refuses the step.
    let Some(parts) = (unsafe { ptr::range_mut(ctx.parts, ctx.len, begin as usize, end as usize) })
    else {
        return;
    };
    #[cfg(feature = "std")]
    {
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| tasks::run(parts)));
        if ran.is_err() {
            ctx.panicked.store(true, Ordering::Release);
        }
    }
    #[cfg(not(feature = "std"))]
    tasks::run(parts);
}

/// The host's task system behind the kernel's [`Executor`].
pub(crate) struct Host(pub(crate) Tasks);

impl Executor for Host {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        let (Some(enqueue), len) = (self.0.enqueue, parts.len()) else {
            tasks::run(parts);
            return;
        };
        let ctx = Context {
            parts: parts.as_mut_ptr(),
            len,
            panicked: AtomicBool::new(false),
            _parts: core::marker::PhantomData,
        };
        let workers = self.0.workers.max(1) as usize;
        let min_range = len.div_ceil(workers).max(1) as u32;
        let context = ptr::context(&ctx);
        // SAFETY: `tapsim_dmd_set_tasks`'s contract: the callbacks run the task as documented
        // and return normally; `ctx` lives until the finish callback has returned.
        unsafe {
            let handle = enqueue(Some(run_items), len as u32, min_range, context, self.0.user);
            if !handle.is_null() {
                if let Some(finish) = self.0.finish {
                    finish(handle, self.0.user);
                }
            }
        }
        if ctx.panicked.load(Ordering::Acquire) {
            // Raised here, on the calling thread, where the boundary catches it and poisons the
            // simulation.
            panic!("a part of a DMD step panicked on a host thread");
        }
    }
}
