//! The burn device the detector runs on, chosen by cargo feature: the pure-Rust `flex`
//! CPU backend by default, `burn-ndarray` with `--features ndarray`.

use burn::module::Module;
use burn::prelude::{Device, Tensor};

use crate::error::DetectorError;
use std::sync::Mutex;

/// The inference device (no autodiff).
pub fn device() -> Device {
    #[cfg(feature = "ndarray")]
    {
        // Deprecated upstream in favour of flex; kept as the project's chosen alternative.
        #[allow(deprecated)]
        Device::ndarray()
    }
    #[cfg(not(feature = "ndarray"))]
    {
        Device::flex()
    }
}

/// The name of the backend in use, for reports.
pub fn name() -> &'static str {
    if cfg!(feature = "ndarray") { "ndarray" } else { "flex" }
}

/// Builds a module with `init` right after seeding `device`, and materialises its
/// parameters before anything else may draw: burn's generator is global and its
/// parameters initialise lazily on first use, so detectors fitted on parallel threads
/// would otherwise get weights that depend on timing.
pub fn seeded<M: Module + Clone>(device: &Device, seed: u64, init: impl FnOnce() -> M) -> M {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    let module = init();
    // Clones share the lazy state: reading them all initialises the original's too.
    let _ = module.clone().into_record();
    module
}

/// A tensor's values, read back to the host.
pub fn to_vec<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, DetectorError> {
    t.into_data().try_to_vec::<f32>().map_err(|e| DetectorError::Backend(format!("{e:?}")))
}

/// Keeps large freed buffers in the process instead of handing them back to the OS.
///
/// Every training batch allocates and frees the same few buffers of megabytes. glibc
/// maps each one fresh (mmap) and unmaps it on free, so every batch page-faults its
/// memory back in: about a quarter of LSTM-VAE training time, measured with `make
/// bench`. Raising the mmap threshold to its maximum (32 MiB) and the trim threshold
/// to 1 GiB keeps them in the heap. Call once at program start; a no-op off glibc.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; a refused value leaves the
    // default in place.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
