//! The burn device the detector runs on, chosen by cargo feature: the pure-Rust `flex`
//! CPU backend by default, `burn-ndarray` with `--features ndarray`.

use burn::prelude::Device;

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
