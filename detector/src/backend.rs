//! The burn device the detector runs on, chosen by cargo feature: the pure-Rust `flex`
//! CPU backend by default, `burn-ndarray` with `--features ndarray`.

use burn::prelude::Device;
use std::sync::Mutex;

/// The inference device (no autodiff).
pub fn device() -> Device {
    #[cfg(feature = "ndarray")]
    {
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

/// Runs `init` (module construction, which draws from burn's generator) right after
/// seeding `device`, with no other seeded construction in between: burn's generator is
/// global, so detectors fitted on parallel threads would otherwise get weights that
/// depend on timing.
pub fn seeded<T>(device: &Device, seed: u64, init: impl FnOnce() -> T) -> T {
    static LOCK: Mutex<()> = Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    init()
}
