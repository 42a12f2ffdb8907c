//! Every cast of a pointer that comes from C, behind typed helpers.
//!
//! Each helper checks what can be checked — NULL, alignment, a length that fits the address space,
//! overlap with the simulation's own storage — and the caller's `# Safety` contract covers the
//! rest (the memory is valid for the access and not used by anyone else during the call).

use core::ffi::c_void;
use core::mem::{align_of, size_of};
use core::ptr::NonNull;

use crate::status::*;
use crate::types::TAPSIM_STORAGE_ALIGN;
use tapsim_kernel::{Storage, StorageSize};

/// What the shared checks need to know of an engine's simulation type: the opaque C type its
/// handle is published as and the magic the header carries while live (different per engine, so
/// a `tapsim_mc *` passed as a `tapsim_dmd *` is refused).
pub(crate) trait Kind: Sized {
    /// The opaque C type a handle is published as.
    type Opaque;
    /// The value of the header's first field while the handle is live.
    const MAGIC: u32;
}

/// What a `tapsim_mc *` or `tapsim_dmd *` points at, inside the simulation's buffer: a header
/// that the boundary reads and writes only through raw pointers (so that a re-entrant call, made
/// while a body holds `&mut` of the [`Body`], touches memory no reference covers), then the body.
#[repr(C)]
pub(crate) struct Handle<S> {
    header: Header,
    body: Body<S>,
}

/// The boundary's record of a handle.
#[repr(C)]
struct Header {
    /// [`Kind::MAGIC`] while live; first, so it can be checked before anything else is read.
    magic: u32,
    /// Set when a call panicked: the state may be half-updated, so every later call is refused.
    poisoned: bool,
    /// Set while a call on this simulation runs: a call made from inside it (a floor callback
    /// calling back into tapsim) is refused, `destroy` included.
    in_call: bool,
    /// Made by `create` (tapsim frees it) rather than `init`.
    owned: bool,
    /// The handle's own address: a copy of its bytes elsewhere (a `memcpy` of the buffer) is not
    /// a handle, however valid its magic.
    address: usize,
    /// Bytes from the buffer's start to the handle (alignment padding).
    offset: usize,
}

/// What a call's body works on: the simulation and the storage region caller buffers must not
/// overlap.
pub(crate) struct Body<S> {
    /// The whole buffer: caller buffers may not overlap it.
    pub(crate) region: Region,
    /// The kernel's simulation.
    pub(crate) sim: S,
    /// The host's task system its steps run on (DMD; `tapsim_dmd_set_tasks`).
    pub(crate) tasks: crate::tasks::Tasks,
}

impl<S: Kind> Handle<S> {
    /// A new, live handle (its address is set by [`install`]).
    pub(crate) fn new(owned: bool, offset: usize, region: Region, sim: S) -> Self {
        Handle {
            header: Header {
                magic: S::MAGIC,
                poisoned: false,
                in_call: false,
                owned,
                address: 0,
                offset,
            },
            body: Body {
                region,
                sim,
                tasks: crate::tasks::Tasks::NONE,
            },
        }
    }
}

/// A flat C configuration struct: `repr(C)`, `struct_size: usize` its first field.
pub(crate) trait ConfigKind: Sized {
    /// The magic of this version.
    const MAGIC: u32;
    /// The struct's `magic` field.
    fn magic(&self) -> u32;
}

// The buffer need only be aligned for doubles; the handle (whose PCG state is a u128) may need
// more, so it sits at the first address of the buffer aligned for it and the layout counts the
// padding that can take.
const _: () = assert!(align_of::<f64>() <= TAPSIM_STORAGE_ALIGN);
const _: () = assert!(align_of::<u32>() <= TAPSIM_STORAGE_ALIGN);

/// `value` as an opaque context pointer for a host callback to hand back (a DMD task's context).
pub(crate) fn context<T>(value: &T) -> *mut c_void {
    (value as *const T).cast_mut().cast()
}

/// The value behind a context pointer made by [`context`].
///
/// # Safety
/// `p` was made by [`context`] from a `T` that is still alive, and is only read through.
pub(crate) unsafe fn from_context<'a, T>(p: *mut c_void) -> &'a T {
    // SAFETY: the caller's contract.
    unsafe { &*p.cast::<T>() }
}

/// Elements `begin .. end` of the array at `start` (of `len` elements) as a slice, or `None` for a
/// range outside it or empty.
///
/// # Safety
/// `start` points at `len` live elements, and no other reference to elements `begin .. end` is
/// used while the slice is.
pub(crate) unsafe fn range_mut<'a, T>(
    start: *mut T,
    len: usize,
    begin: usize,
    end: usize,
) -> Option<&'a mut [T]> {
    if begin >= end || end > len {
        return None;
    }
    // SAFETY: the caller's contract; `begin .. end` lies inside the array.
    Some(unsafe { core::slice::from_raw_parts_mut(start.add(begin), end - begin) })
}

/// A byte range that caller buffers must not overlap (a simulation's storage), or none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Region {
    start: usize,
    end: usize,
}

impl Region {
    /// No region: nothing to avoid.
    pub(crate) const NONE: Region = Region { start: 0, end: 0 };

    fn overlaps(&self, start: usize, bytes: usize) -> bool {
        bytes > 0 && start < self.end && self.start < start + bytes
    }
}

/// An output location checked for NULL, alignment and aliasing. It is written only by
/// [`Out::write`], so a body that fails before writing leaves the caller's memory untouched.
pub(crate) struct Out<T>(NonNull<T>);

impl<T> Out<T> {
    /// Writes the output (without reading or dropping the old contents).
    pub(crate) fn write(self, value: T) {
        // SAFETY: checked at construction; the constructor's caller vouched for validity.
        unsafe { self.0.as_ptr().write(value) }
    }
}

/// Checks the optional output `p` (NULL or writable for one `T`, outside `avoid`), runs `op`, and
/// writes its result there only if it succeeded: the shape of every call that starts or advances
/// an operation and reports its progress.
///
/// # Safety
/// As [`optional_output`].
pub(crate) unsafe fn run_reporting<T, R: Into<T>>(
    p: *mut T,
    avoid: Region,
    op: impl FnOnce() -> Result<R, tapsim_status>,
) -> Result<(), tapsim_status> {
    // SAFETY: the caller's contract.
    let out = unsafe { optional_output(p, &avoid) }?;
    let value = op()?;
    write_optional(out, value.into());
    Ok(())
}

/// Writes `value` to an output the caller may have left NULL (see [`optional_output`]).
pub(crate) fn write_optional<T>(out: Option<Out<T>>, value: T) {
    if let Some(out) = out {
        out.write(value);
    }
}

/// Checks `p` for `bytes` bytes of `T`: not NULL, aligned, inside the address space, outside
/// `avoid`.
fn check<T>(p: *const T, bytes: usize, avoid: &Region) -> Result<NonNull<T>, tapsim_status> {
    let nn = NonNull::new(p.cast_mut()).ok_or(TAPSIM_ERR_NULL)?;
    let address = p as usize;
    if !address.is_multiple_of(align_of::<T>()) {
        return Err(TAPSIM_ERR_MISALIGNED);
    }
    if bytes > isize::MAX as usize || address.checked_add(bytes).is_none() {
        return Err(TAPSIM_ERR_INVALID_ARGUMENT);
    }
    if avoid.overlaps(address, bytes) {
        return Err(TAPSIM_ERR_ALIASED);
    }
    Ok(nn)
}

fn slice_bytes<T>(len: usize) -> Result<usize, tapsim_status> {
    len.checked_mul(size_of::<T>())
        .ok_or(TAPSIM_ERR_INVALID_ARGUMENT)
}

/// A required output.
///
/// # Safety
/// `p` is NULL or valid for a write of one `T`.
pub(crate) unsafe fn output<T>(p: *mut T, avoid: &Region) -> Result<Out<T>, tapsim_status> {
    Ok(Out(check(p, size_of::<T>(), avoid)?))
}

/// An output the caller may leave NULL.
///
/// # Safety
/// As [`output`].
pub(crate) unsafe fn optional_output<T>(
    p: *mut T,
    avoid: &Region,
) -> Result<Option<Out<T>>, tapsim_status> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: the caller's contract.
        unsafe { output(p, avoid) }.map(Some)
    }
}

/// An input array of `len` elements.
///
/// # Safety
/// `p` is NULL or valid for reads of `len` elements of `T`, not written during the call.
pub(crate) unsafe fn input_slice<'a, T>(
    p: *const T,
    len: usize,
    avoid: &Region,
) -> Result<&'a [T], tapsim_status> {
    let nn = check(p, slice_bytes::<T>(len)?, avoid)?;
    // SAFETY: checked for NULL, alignment and size; validity is the caller's contract.
    Ok(unsafe { core::slice::from_raw_parts(nn.as_ptr(), len) })
}

/// An output array of `len` elements (its old contents are never read).
///
/// # Safety
/// `p` is NULL or valid for writes of `len` elements of `T`, not used by anyone else during the
/// call, and — as for any C array of doubles — holds initialised bits.
pub(crate) unsafe fn output_slice<'a, T>(
    p: *mut T,
    len: usize,
    avoid: &Region,
) -> Result<&'a mut [T], tapsim_status> {
    let nn = check(p, slice_bytes::<T>(len)?, avoid)?;
    // SAFETY: as `input_slice`, for writes.
    Ok(unsafe { core::slice::from_raw_parts_mut(nn.as_ptr(), len) })
}

/// A configuration made by `tapsim_mc_config_default` (or `tapsim_dmd_config_default`) of this
/// version.
///
/// # Safety
/// `p` is NULL or valid for reads of at least its own `struct_size` bytes.
pub(crate) unsafe fn config<'a, C: ConfigKind>(p: *const C) -> Result<&'a C, tapsim_status> {
    // Only the first field is read before its size is known: a stale, shorter struct is never
    // read past its end.
    let nn = check(p, size_of::<usize>(), &Region::NONE)?;
    // SAFETY: `struct_size` is the first field of every version of the `repr(C)` struct.
    let size = unsafe { nn.as_ptr().cast::<usize>().read() };
    if size != size_of::<C>() {
        return Err(TAPSIM_ERR_CONFIG_VERSION);
    }
    // SAFETY: the struct is as large as this version's; every bit pattern of its fields is valid.
    let config = unsafe { &*nn.as_ptr() };
    if config.magic() != C::MAGIC {
        return Err(TAPSIM_ERR_CONFIG_VERSION);
    }
    Ok(config)
}

/// The live handle behind `p` (poisoned or not, in a call or not): checked for NULL, alignment,
/// the live magic of `S` and its own address.
///
/// # Safety
/// `p` is NULL or points at memory valid for reads of a `u32`; if that holds the live magic, at a
/// handle of `S` made by `init` / `create`, used by no other thread during the call.
unsafe fn live<S: Kind>(p: *mut S::Opaque) -> Result<NonNull<Handle<S>>, tapsim_status> {
    let nn = check(p.cast::<Handle<S>>(), size_of::<u32>(), &Region::NONE)?;
    // SAFETY: `magic` is the first field of the `repr(C)` handle; read alone before anything else.
    let magic = unsafe { nn.as_ptr().cast::<u32>().read() };
    if magic != S::MAGIC {
        return Err(TAPSIM_ERR_BAD_HANDLE);
    }
    // SAFETY: the magic says it is a handle we wrote, so the whole header is readable; read
    // through the raw pointer, never through a reference (a body may hold `&mut` of the body).
    let address = unsafe { (*nn.as_ptr()).header.address };
    if address != nn.as_ptr() as usize {
        return Err(TAPSIM_ERR_BAD_HANDLE);
    }
    Ok(nn)
}

/// A call in progress on a handle: [`enter`] marked it, dropping this unmarks it.
pub(crate) struct Call<S> {
    handle: NonNull<Handle<S>>,
}

impl<S> Call<S> {
    /// The simulation and its region, for the call's body.
    pub(crate) fn body(&mut self) -> &mut Body<S> {
        // SAFETY: `enter` checked the handle and marked it in a call: until this `Call` is dropped
        // no other call reaches the body (a re-entrant one is refused after reading the header
        // alone), so this is the only reference to it.
        unsafe { &mut (*self.handle.as_ptr()).body }
    }

    /// Marks the simulation poisoned (its body panicked).
    pub(crate) fn poison(&mut self) {
        // SAFETY: as `body`; the header is written through the raw pointer.
        unsafe { (*self.handle.as_ptr()).header.poisoned = true };
    }
}

impl<S> Drop for Call<S> {
    fn drop(&mut self) {
        // SAFETY: as `Call::body`.
        unsafe { (*self.handle.as_ptr()).header.in_call = false };
    }
}

/// Starts a call on the live, unpoisoned simulation behind `p`, not already in a call.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_BAD_HANDLE` (not live, or a copy),
/// `TAPSIM_ERR_REENTRANT` (a call on it has not returned yet), `TAPSIM_ERR_POISONED`.
///
/// # Safety
/// As [`live`].
pub(crate) unsafe fn enter<S: Kind>(p: *mut S::Opaque) -> Result<Call<S>, tapsim_status> {
    // SAFETY: the caller's contract.
    let handle = unsafe { live::<S>(p) }?;
    let header = {
        // SAFETY: checked by `live`; the header is only ever accessed through raw pointers.
        unsafe { core::ptr::addr_of_mut!((*handle.as_ptr()).header) }
    };
    // SAFETY: as above.
    unsafe {
        if (*header).in_call {
            return Err(TAPSIM_ERR_REENTRANT);
        }
        if (*header).poisoned {
            return Err(TAPSIM_ERR_POISONED);
        }
        (*header).in_call = true;
    }
    Ok(Call { handle })
}

/// What [`retire`] found: the memory to free, if tapsim owns it.
#[cfg(feature = "std")]
pub(crate) struct Retired {
    /// The buffer's start.
    pub(crate) buffer: *mut c_void,
    /// Its size in bytes.
    pub(crate) bytes: usize,
}

/// Ends the life of the handle behind `p` (poisoned or not), made by `create`: clears its magic
/// and says which memory to free.
///
/// # Errors
/// As [`enter`] (but a poisoned handle is retired too), and `TAPSIM_ERR_NOT_OWNED` (made by
/// `init`: the caller owns that memory). Nothing changes on error.
///
/// # Safety
/// As [`live`]; `p` is not used after a successful return.
#[cfg(feature = "std")]
pub(crate) unsafe fn retire<S: Kind>(p: *mut S::Opaque) -> Result<Retired, tapsim_status> {
    // SAFETY: the caller's contract.
    let handle = unsafe { live::<S>(p) }?;
    let h = handle.as_ptr();
    // SAFETY: checked by `live`; raw accesses only. Nothing holds a reference into the handle
    // (`in_call` says no call on it is running), so dropping the simulation in place is sound.
    unsafe {
        if (*h).header.in_call {
            return Err(TAPSIM_ERR_REENTRANT);
        }
        if !(*h).header.owned {
            return Err(TAPSIM_ERR_NOT_OWNED);
        }
        let offset = (*h).header.offset;
        let bytes = (*h).body.region.end - (*h).body.region.start;
        (*h).header.magic = 0;
        core::ptr::drop_in_place(core::ptr::addr_of_mut!((*h).body));
        Ok(Retired {
            buffer: h.cast::<u8>().sub(offset).cast(),
            bytes,
        })
    }
}

/// Where the handle, the floats and the words go in one caller buffer: padding up to the handle's
/// alignment (at most `slack` bytes), the handle, the floats, the words. Offsets are from the
/// handle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    slack: usize,
    floats_at: usize,
    floats: usize,
    words_at: usize,
    words: usize,
    /// Bytes the whole buffer needs.
    pub(crate) total: usize,
}

impl Layout {
    /// The layout for kernel storage `size`: handle, then floats, then words, each aligned.
    pub(crate) fn new<S: Kind>(size: StorageSize) -> Result<Layout, tapsim_status> {
        const { assert!(align_of::<Handle<S>>().is_multiple_of(TAPSIM_STORAGE_ALIGN)) };
        let round = |n: usize| n.div_ceil(TAPSIM_STORAGE_ALIGN) * TAPSIM_STORAGE_ALIGN;
        let floats_at = round(size_of::<Handle<S>>());
        let words_at = size
            .floats
            .checked_mul(size_of::<f64>())
            .and_then(|b| b.checked_add(floats_at))
            .ok_or(TAPSIM_ERR_CAPACITY)?;
        let slack = align_of::<Handle<S>>() - TAPSIM_STORAGE_ALIGN;
        let total = size
            .words
            .checked_mul(size_of::<u32>())
            .and_then(|b| b.checked_add(words_at))
            .and_then(|b| b.checked_add(slack))
            .filter(|&t| t <= isize::MAX as usize)
            .ok_or(TAPSIM_ERR_CAPACITY)?;
        Ok(Layout {
            slack,
            floats_at,
            floats: size.floats,
            words_at,
            words: size.words,
            total,
        })
    }
}

/// A caller buffer carved by a [`Layout`]: where the handle goes and the kernel's storage.
pub(crate) struct Carved<S> {
    pub(crate) handle: NonNull<Handle<S>>,
    /// Bytes from the buffer's start to the handle.
    pub(crate) offset: usize,
    pub(crate) storage: Storage<'static>,
    pub(crate) region: Region,
}

/// The byte range of a storage buffer, checked: not NULL, aligned to `TAPSIM_STORAGE_ALIGN`, large
/// enough for `layout`. Nothing is read or written.
pub(crate) fn buffer_region(
    buffer: *mut c_void,
    len: usize,
    layout: &Layout,
) -> Result<Region, tapsim_status> {
    if buffer.is_null() {
        return Err(TAPSIM_ERR_NULL);
    }
    let address = buffer as usize;
    if !address.is_multiple_of(TAPSIM_STORAGE_ALIGN) {
        return Err(TAPSIM_ERR_MISALIGNED);
    }
    if len < layout.total {
        return Err(TAPSIM_ERR_STORAGE_TOO_SMALL);
    }
    let end = address
        .checked_add(layout.total)
        .ok_or(TAPSIM_ERR_INVALID_ARGUMENT)?;
    Ok(Region {
        start: address,
        end,
    })
}

/// Carves `buffer` (`len` bytes): checks it, zeroes the storage part, and hands out its pieces.
///
/// # Safety
/// `buffer` is NULL or valid for reads and writes of `len` bytes, and stays valid and otherwise
/// unused for as long as the simulation made in it is used.
pub(crate) unsafe fn carve<S: Kind>(
    buffer: *mut c_void,
    len: usize,
    layout: &Layout,
) -> Result<Carved<S>, tapsim_status> {
    let region = buffer_region(buffer, len, layout)?;
    let start = NonNull::new(buffer.cast::<u8>()).ok_or(TAPSIM_ERR_NULL)?;
    let offset = (start.as_ptr() as usize).next_multiple_of(align_of::<Handle<S>>())
        - start.as_ptr() as usize;
    debug_assert!(offset <= layout.slack);
    // SAFETY: every piece lies inside the checked `layout.total` bytes (the padding is at most
    // `slack`), each aligned (the handle to its own alignment, the arrays to 8 after it); zeroed
    // before they are viewed as numbers; the pieces do not overlap each other or the handle.
    unsafe {
        let base = start.add(offset);
        let floats = base.as_ptr().add(layout.floats_at).cast::<f64>();
        let words = base.as_ptr().add(layout.words_at).cast::<u32>();
        floats.write_bytes(0, layout.floats);
        words.write_bytes(0, layout.words);
        Ok(Carved {
            handle: base.cast::<Handle<S>>(),
            offset,
            storage: Storage {
                floats: core::slice::from_raw_parts_mut(floats, layout.floats),
                words: core::slice::from_raw_parts_mut(words, layout.words),
            },
            region,
        })
    }
}

/// Writes a new handle into its place in a carved buffer, recording its address, and returns its
/// C name.
pub(crate) fn install<S: Kind>(
    carved_handle: NonNull<Handle<S>>,
    mut handle: Handle<S>,
) -> *mut S::Opaque {
    handle.header.address = carved_handle.as_ptr() as usize;
    // SAFETY: `carve` checked the place: inside the buffer, aligned, not overlapping the storage.
    unsafe { carved_handle.as_ptr().write(handle) };
    carved_handle.as_ptr().cast()
}

/// Allocates `layout.total` bytes aligned to `TAPSIM_STORAGE_ALIGN`, or NULL.
#[cfg(feature = "std")]
pub(crate) fn allocate(layout: &Layout) -> *mut c_void {
    match std::alloc::Layout::from_size_align(layout.total.max(1), TAPSIM_STORAGE_ALIGN) {
        // SAFETY: the size is non-zero.
        Ok(l) => unsafe { std::alloc::alloc(l) }.cast(),
        Err(_) => core::ptr::null_mut(),
    }
}

/// Frees memory from [`allocate`] of `bytes` bytes; NULL is ignored.
///
/// # Safety
/// `p` is NULL or came from [`allocate`] with a layout of `bytes` total bytes and is not used
/// afterwards.
#[cfg(feature = "std")]
pub(crate) unsafe fn free(p: *mut c_void, bytes: usize) {
    if p.is_null() {
        return;
    }
    if let Ok(l) = std::alloc::Layout::from_size_align(bytes.max(1), TAPSIM_STORAGE_ALIGN) {
        // SAFETY: the caller's contract.
        unsafe { std::alloc::dealloc(p.cast(), l) }
    }
}
