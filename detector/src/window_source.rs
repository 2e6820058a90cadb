//! Where a method's pre-training sequences come from: a list held in memory, or the
//! normal feeding windows of a [`Selection`] read part by part from its dataset, so
//! pre-training on many executions does not hold them all.

use feedlab_dataset::selection::Selection;

use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;

/// Normal sequences visited in order, once per pass.
pub trait WindowSource: Sync {
    /// Calls `f` with each window in order; stops at the first error.
    fn each(&self, f: &mut dyn FnMut(RawWindow) -> Result<(), DetectorError>) -> Result<(), DetectorError>;

    /// What names these windows without reading them, for memoising what is fitted on
    /// them (`None`: not memoised, every fit reads them itself).
    fn identity(&self) -> Option<String> {
        None
    }
}

impl WindowSource for [RawWindow] {
    fn each(&self, f: &mut dyn FnMut(RawWindow) -> Result<(), DetectorError>) -> Result<(), DetectorError> {
        self.iter().try_for_each(|w| f(w.clone()))
    }
}

impl WindowSource for Vec<RawWindow> {
    fn each(&self, f: &mut dyn FnMut(RawWindow) -> Result<(), DetectorError>) -> Result<(), DetectorError> {
        self.as_slice().each(f)
    }
}

impl<const N: usize> WindowSource for [RawWindow; N] {
    fn each(&self, f: &mut dyn FnMut(RawWindow) -> Result<(), DetectorError>) -> Result<(), DetectorError> {
        self.as_slice().each(f)
    }
}

/// The feeding windows of the normal executions of `executions`, in `channels`.
///
/// # Examples
/// ```
/// use feedlab_dataset::selection::Selection;
/// use feedlab_detector::channels::ChannelSet;
/// use feedlab_detector::window_source::{NormalWindows, WindowSource};
///
/// let executions = Selection::empty();
/// let windows = NormalWindows { executions: &executions, channels: &ChannelSet::raw17() };
/// let mut seen = 0;
/// windows.each(&mut |_| {
///     seen += 1;
///     Ok(())
/// })?;
/// assert_eq!(seen, 0);
/// # Ok::<(), feedlab_detector::DetectorError>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct NormalWindows<'a> {
    /// The executions (anomalous ones are passed over without a window).
    pub executions: &'a Selection,
    /// The channels read.
    pub channels: &'a ChannelSet,
}

impl WindowSource for NormalWindows<'_> {
    fn each(&self, f: &mut dyn FnMut(RawWindow) -> Result<(), DetectorError>) -> Result<(), DetectorError> {
        self.executions.for_each(|e| if e.label.is_anomalous() { Ok(()) } else { f(self.channels.window(e)?) })
    }

    fn identity(&self) -> Option<String> {
        Some(format!("{} {}", self.executions.identity()?, self.channels.joined()))
    }
}
