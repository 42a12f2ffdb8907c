//! The one core behind `tapsim_mc_*` and `tapsim_dmd_*`: every call the two engines share at
//! the boundary, written once over the [`Engine`] trait (configuration checks, storage size,
//! creation in caller memory or on the heap, destruction, pour, advance, cancel, measures and
//! profiles, the state hash and snapshots). The exported functions in [`crate::mc`] and
//! [`crate::dmd`] carry the C names and documentation and delegate here.
//!
//! What differs between the engines — their configuration, measures and vectors — stays in
//! [`crate::mc`] and [`crate::dmd`]; every rule about handles, storage and guards lives here and
//! in `ptr` and `boundary`.

use core::ffi::c_void;

use tapsim_kernel::dmd::{Dmd, DmdConfig};
use tapsim_kernel::mc::{Mc, McConfig};
use tapsim_kernel::{Error, Storage, StorageSize};

use crate::dmd::tapsim_dmd;
use crate::mc::tapsim_mc;
use crate::ptr::{self, Body, ConfigKind, Handle, Kind, Layout, Region};
use crate::status::*;
use crate::tasks::{Host, Tasks};
use crate::types::{
    tapsim_dmd_config, tapsim_dmd_measures, tapsim_dmd_progress, tapsim_mc_config,
    tapsim_mc_measures, tapsim_mc_progress, TAPSIM_FIELD_NONE,
};

/// Marks a live MC handle (the first field of its header).
pub(crate) const MC_HANDLE_MAGIC: u32 = 0x7A95_3C01;
/// Marks a live DMD handle; differs from the MC handle's, so a `tapsim_mc *` passed as a
/// `tapsim_dmd *` is refused (`TAPSIM_ERR_BAD_HANDLE`).
pub(crate) const DMD_HANDLE_MAGIC: u32 = 0x7A95_3C02;

/// An engine's simulation as the boundary sees it: what differs between the engines (their
/// configuration, progress and measures), so that every shared call is written once below.
pub(crate) trait Engine: Kind {
    /// The kernel's configuration.
    type Config;
    /// The flat C configuration.
    type CConfig: ConfigKind;
    /// The C progress of an operation.
    type Progress;
    /// The C measures.
    type Measures;
    /// The kernel configuration of a C one (checking what the kernel's types cannot hold).
    fn config(c: &Self::CConfig) -> Result<Self::Config, tapsim_status>;
    /// The C form of this simulation's configuration.
    fn c_config(&self) -> Self::CConfig;
    /// The storage a simulation of `config` needs.
    fn storage_size(config: &Self::Config) -> Result<StorageSize, Error>;
    /// A simulation of `config` over `storage`.
    fn create(config: &Self::Config, storage: Storage<'static>) -> Result<Self, Error>;
    /// The largest snapshot of `config`.
    fn max_snapshot_size(config: &Self::Config) -> Result<usize, Error>;
    /// Advances the operation in progress by at most `budget` (> 0) units, on `tasks` (DMD).
    fn advance(&mut self, budget: u64, tasks: &Tasks) -> Result<Self::Progress, Error>;
    /// Stops the operation in progress.
    fn cancel(&mut self);
    /// Measures the bed.
    fn measure(&mut self) -> Result<Self::Measures, Error>;
    /// Bins of the density profile at width `bin`.
    fn profile_len(&self, bin: f64) -> Result<usize, Error>;
    /// The density profile at width `bin` into `out`; the bins written.
    fn profile(&self, bin: f64, out: &mut [f64]) -> Result<usize, Error>;
    /// The state hash.
    fn state_hash(&self) -> u64;
    /// Bytes of a snapshot of the current state.
    fn snapshot_size(&self) -> usize;
    /// Writes a snapshot into `out`; its length.
    fn write_snapshot(&self, out: &mut [u8]) -> Result<usize, Error>;
    /// Replaces the state with a snapshot's.
    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), Error>;
}

/// The methods every engine has under the same names: one impl per engine, no body written twice.
macro_rules! engine_methods {
    ($sim:ty, $config:ty) => {
        fn storage_size(config: &$config) -> Result<StorageSize, Error> {
            <$sim>::storage_size(config)
        }
        fn create(config: &$config, storage: Storage<'static>) -> Result<Self, Error> {
            <$sim>::new(config, storage)
        }
        fn max_snapshot_size(config: &$config) -> Result<usize, Error> {
            <$sim>::max_snapshot_size(config)
        }
        fn cancel(&mut self) {
            <$sim>::cancel(self)
        }
        fn profile_len(&self, bin: f64) -> Result<usize, Error> {
            <$sim>::profile_len(self, bin)
        }
        fn profile(&self, bin: f64, out: &mut [f64]) -> Result<usize, Error> {
            <$sim>::profile(self, bin, out)
        }
        fn state_hash(&self) -> u64 {
            <$sim>::state_hash(self)
        }
        fn snapshot_size(&self) -> usize {
            <$sim>::snapshot_size(self)
        }
        fn write_snapshot(&self, out: &mut [u8]) -> Result<usize, Error> {
            <$sim>::write_snapshot(self, out)
        }
        fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), Error> {
            <$sim>::read_snapshot(self, bytes)
        }
    };
}

impl Kind for Mc<'static> {
    type Opaque = tapsim_mc;
    const MAGIC: u32 = MC_HANDLE_MAGIC;
}

impl Engine for Mc<'static> {
    type Config = McConfig;
    type CConfig = tapsim_mc_config;
    type Progress = tapsim_mc_progress;
    type Measures = tapsim_mc_measures;
    fn config(c: &tapsim_mc_config) -> Result<McConfig, tapsim_status> {
        c.to_kernel()
    }
    fn c_config(&self) -> tapsim_mc_config {
        tapsim_mc_config::from_kernel(Mc::config(self))
    }
    fn measure(&mut self) -> Result<tapsim_mc_measures, Error> {
        Mc::measure(self).map(Into::into)
    }
    fn advance(&mut self, budget: u64, _: &Tasks) -> Result<tapsim_mc_progress, Error> {
        Mc::advance(self, budget).map(Into::into)
    }
    engine_methods!(Mc<'static>, McConfig);
}

impl Kind for Dmd<'static> {
    type Opaque = tapsim_dmd;
    const MAGIC: u32 = DMD_HANDLE_MAGIC;
}

impl Engine for Dmd<'static> {
    type Config = DmdConfig;
    type CConfig = tapsim_dmd_config;
    type Progress = tapsim_dmd_progress;
    type Measures = tapsim_dmd_measures;
    fn config(c: &tapsim_dmd_config) -> Result<DmdConfig, tapsim_status> {
        Ok(c.to_kernel())
    }
    fn c_config(&self) -> tapsim_dmd_config {
        tapsim_dmd_config::from_kernel(Dmd::config(self))
    }
    fn measure(&mut self) -> Result<tapsim_dmd_measures, Error> {
        Dmd::measure(self).map(|m| tapsim_dmd_measures::new(&m))
    }
    fn advance(&mut self, budget: u64, tasks: &Tasks) -> Result<tapsim_dmd_progress, Error> {
        dmd_advance(self, budget, tasks).map(Into::into)
    }
    engine_methods!(Dmd<'static>, DmdConfig);
}

/// Advances a DMD simulation, its steps on the host's task system if one is set.
pub(crate) fn dmd_advance(
    sim: &mut Dmd<'static>,
    budget: u64,
    tasks: &Tasks,
) -> Result<tapsim_kernel::dmd::Progress, Error> {
    if tasks.set() {
        sim.advance_on(budget, &mut Host(*tasks))
    } else {
        sim.advance(budget)
    }
}

/// Runs a DMD simulation's operation in progress to its end (what the blocking pour and tap do
/// after beginning it), its steps on `tasks`.
pub(crate) fn dmd_finish(
    sim: &mut Dmd<'static>,
    tasks: &Tasks,
) -> Result<tapsim_kernel::dmd::Progress, Error> {
    let mut used = 0;
    loop {
        let p = dmd_advance(sim, u64::MAX, tasks)?;
        used += p.used;
        if p.done() {
            return Ok(tapsim_kernel::dmd::Progress { used, ..p });
        }
    }
}

/// The kernel configuration behind a C configuration pointer.
///
/// # Safety
/// `config` is NULL or points at a readable C configuration of `E`.
pub(crate) unsafe fn read_config<E: Engine>(
    config: *const E::CConfig,
) -> Result<E::Config, tapsim_status> {
    // SAFETY: the caller's contract.
    E::config(unsafe { ptr::config(config) }?)
}

/// The kernel's error as a status.
pub(crate) fn kernel<T>(result: Result<T, Error>) -> Result<T, tapsim_status> {
    result.map_err(from_error)
}

/// The byte layout a configuration needs.
pub(crate) fn layout<E: Engine>(config: &E::Config) -> Result<Layout, tapsim_status> {
    Layout::new::<E>(kernel(E::storage_size(config))?)
}

/// The body of `tapsim_*_init`: a simulation of `config` in the caller's `buffer`, its handle
/// written to `*sim`.
///
/// # Safety
/// `buffer` is NULL or valid for reads and writes of `len` bytes, and stays valid and otherwise
/// unused while the simulation is used; `config` is NULL or readable; `sim` is NULL or writable.
pub(crate) unsafe fn init<E: Engine>(
    buffer: *mut c_void,
    len: usize,
    config: *const E::CConfig,
    sim: *mut *mut E::Opaque,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let config = &unsafe { read_config::<E>(config) }?;
    let layout = layout::<E>(config)?;
    let region = ptr::buffer_region(buffer, len, &layout)?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(sim, &region) }?;
    // SAFETY: the function's contract.
    let carved = unsafe { ptr::carve::<E>(buffer, len, &layout) }?;
    let engine = kernel(E::create(config, carved.storage))?;
    let handle = Handle::new(false, carved.offset, carved.region, engine);
    out.write(ptr::install(carved.handle, handle));
    Ok(())
}

/// The body of `tapsim_*_create`: a simulation of `config` in memory allocated once, its handle
/// written to `*sim`.
///
/// # Safety
/// `config` is NULL or readable; `sim` is NULL or writable.
#[cfg(feature = "std")]
pub(crate) unsafe fn create<E: Engine>(
    config: *const E::CConfig,
    sim: *mut *mut E::Opaque,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let config = &unsafe { read_config::<E>(config) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(sim, &Region::NONE) }?;
    let layout = layout::<E>(config)?;
    let buffer = ptr::allocate(&layout);
    // SAFETY: `buffer` is NULL or fresh memory of `layout.total` bytes, owned by the handle.
    let carved = match unsafe { ptr::carve::<E>(buffer, layout.total, &layout) } {
        Ok(carved) => carved,
        Err(status) => {
            let status = if buffer.is_null() {
                TAPSIM_ERR_OUT_OF_MEMORY
            } else {
                status
            };
            // SAFETY: from `allocate` above, never handed out.
            unsafe { ptr::free(buffer, layout.total) };
            return Err(status);
        }
    };
    let engine = match E::create(config, carved.storage) {
        Ok(engine) => engine,
        Err(error) => {
            // SAFETY: as above.
            unsafe { ptr::free(buffer, layout.total) };
            return Err(from_error(error));
        }
    };
    let handle = Handle::new(true, carved.offset, carved.region, engine);
    out.write(ptr::install(carved.handle, handle));
    Ok(())
}

/// The body of `tapsim_*_destroy`: frees a simulation made by create (poisoned or not); NULL is
/// fine.
///
/// # Safety
/// `sim` is NULL or a handle of `E` not yet destroyed, used by no other thread.
#[cfg(feature = "std")]
pub(crate) unsafe fn destroy<E: Engine>(sim: *mut E::Opaque) -> Result<(), tapsim_status> {
    if sim.is_null() {
        return Ok(());
    }
    // SAFETY: the function's contract.
    let retired = unsafe { ptr::retire::<E>(sim) }?;
    // SAFETY: an owned handle's buffer came from `allocate` of `bytes` bytes.
    unsafe { ptr::free(retired.buffer, retired.bytes) };
    Ok(())
}

/// The body of `tapsim_*_storage_size`.
///
/// # Safety
/// `config` is NULL or readable; `size` is NULL or writable.
pub(crate) unsafe fn storage_size<E: Engine>(
    config: *const E::CConfig,
    size: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let config = unsafe { read_config::<E>(config) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(size, &Region::NONE) }?;
    out.write(layout::<E>(&config)?.total);
    Ok(())
}

/// The body of `tapsim_*_config_field`.
///
/// # Safety
/// `config` is NULL or readable; `field` is NULL or writable.
pub(crate) unsafe fn config_field<E: Engine>(
    config: *const E::CConfig,
    field: *mut u32,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let config = unsafe { read_config::<E>(config) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(field, &Region::NONE) }?;
    out.write(match E::storage_size(&config) {
        Err(Error::InvalidConfig(f)) => crate::types::field(f),
        _ => TAPSIM_FIELD_NONE,
    });
    Ok(())
}

/// The body of `tapsim_*_snapshot_max_size`.
///
/// # Safety
/// `config` is NULL or readable; `size` is NULL or writable.
pub(crate) unsafe fn snapshot_max_size<E: Engine>(
    config: *const E::CConfig,
    size: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let config = unsafe { read_config::<E>(config) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(size, &Region::NONE) }?;
    out.write(kernel(E::max_snapshot_size(&config))?);
    Ok(())
}

/// Runs `op` on the simulation and writes its progress to `progress` (may be NULL) only if it
/// succeeded: the body of every call that starts or advances an operation.
///
/// # Safety
/// `progress` is NULL or writable.
pub(crate) unsafe fn reporting<E: Engine, R: Into<E::Progress>>(
    h: &mut Body<E>,
    progress: *mut E::Progress,
    op: impl FnOnce(&mut E) -> Result<R, Error>,
) -> Result<(), tapsim_status> {
    let sim = &mut h.sim;
    // SAFETY: the function's contract.
    unsafe { ptr::run_reporting(progress, h.region, || kernel(op(sim))) }
}

/// The body of `tapsim_*_advance`: budget 0 is refused.
///
/// # Safety
/// `progress` is NULL or writable.
pub(crate) unsafe fn advance<E: Engine>(
    h: &mut Body<E>,
    budget: u64,
    progress: *mut E::Progress,
) -> Result<(), tapsim_status> {
    if budget == 0 {
        return Err(TAPSIM_ERR_INVALID_ARGUMENT);
    }
    // SAFETY: the function's contract.
    let tasks = h.tasks;
    // SAFETY: the function's contract.
    unsafe { reporting(h, progress, |sim| sim.advance(budget, &tasks)) }
}

/// The body of `tapsim_*_cancel`.
pub(crate) fn cancel<E: Engine>(h: &mut Body<E>) -> Result<(), tapsim_status> {
    h.sim.cancel();
    Ok(())
}

/// The body of `tapsim_*_measure`.
///
/// # Safety
/// `measures` is NULL or writable.
pub(crate) unsafe fn measure<E: Engine>(
    h: &mut Body<E>,
    measures: *mut E::Measures,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(measures, &h.region) }?;
    out.write(kernel(h.sim.measure())?);
    Ok(())
}

/// The body of `tapsim_*_profile_len`.
///
/// # Safety
/// `len` is NULL or writable.
pub(crate) unsafe fn profile_len<E: Engine>(
    h: &mut Body<E>,
    bin: f64,
    len: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(len, &h.region) }?;
    out.write(kernel(h.sim.profile_len(bin))?);
    Ok(())
}

/// The body of `tapsim_*_profile`.
///
/// # Safety
/// `out` is NULL or writable for `len` doubles; `written` is NULL or writable.
pub(crate) unsafe fn profile<E: Engine>(
    h: &mut Body<E>,
    bin: f64,
    out: *mut f64,
    len: usize,
    written: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let written = unsafe { ptr::output(written, &h.region) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output_slice(out, len, &h.region) }?;
    written.write(kernel(h.sim.profile(bin, out))?);
    Ok(())
}

/// The body of `tapsim_*_get_config`.
///
/// # Safety
/// `config` is NULL or writable.
pub(crate) unsafe fn get_config<E: Engine>(
    h: &mut Body<E>,
    config: *mut E::CConfig,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(config, &h.region) }?;
    out.write(h.sim.c_config());
    Ok(())
}

/// The body of `tapsim_*_state_hash`.
///
/// # Safety
/// `hash` is NULL or writable.
pub(crate) unsafe fn state_hash<E: Engine>(
    h: &mut Body<E>,
    hash: *mut u64,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(hash, &h.region) }?;
    out.write(h.sim.state_hash());
    Ok(())
}

/// The body of `tapsim_*_snapshot_size`.
///
/// # Safety
/// `size` is NULL or writable.
pub(crate) unsafe fn snapshot_size<E: Engine>(
    h: &mut Body<E>,
    size: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output(size, &h.region) }?;
    out.write(h.sim.snapshot_size());
    Ok(())
}

/// The body of `tapsim_*_snapshot_write`.
///
/// # Safety
/// `out` is NULL or writable for `len` bytes; `written` is NULL or writable.
pub(crate) unsafe fn snapshot_write<E: Engine>(
    h: &mut Body<E>,
    out: *mut u8,
    len: usize,
    written: *mut usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let written = unsafe { ptr::output(written, &h.region) }?;
    // SAFETY: the function's contract.
    let out = unsafe { ptr::output_slice(out, len, &h.region) }?;
    written.write(kernel(h.sim.write_snapshot(out))?);
    Ok(())
}

/// The body of `tapsim_*_snapshot_read`.
///
/// # Safety
/// `bytes` is NULL or readable for `len` bytes.
pub(crate) unsafe fn snapshot_read<E: Engine>(
    h: &mut Body<E>,
    bytes: *const u8,
    len: usize,
) -> Result<(), tapsim_status> {
    // SAFETY: the function's contract.
    let bytes = unsafe { ptr::input_slice(bytes, len, &h.region) }?;
    kernel(h.sim.read_snapshot(bytes))
}
