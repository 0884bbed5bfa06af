//! The common interface of every score source (paper, supplementary "score comparison":
//! learned VAE scores vs vibration, traction and raw torque baselines).
//!
//! A source consumes synchronised base-rate rows (one row = S channel values, already in the
//! profile's channel order, *not* normalised) and now and then emits a raw cost: >= 0,
//! higher = harder terrain. Costs become traversability scores in [0, 1] through
//! [`crate::score::CostCalibration`] against the reference terrain, then the trailing minimum.
//! `push_row` never allocates.

/// A streaming score source.
pub trait ScoreSource {
    /// Short name used in JSON (`"vibration"`, `"torque"`, `"traction"`, `"vae"`).
    fn name(&self) -> &'static str;
    /// Forget per-run filter state (a new run or a gap that invalidated the stream).
    fn reset(&mut self);
    /// Push one synchronised row at time `t` (s). Returns a cost when one is due.
    fn push_row(&mut self, t: f64, row: &[f32]) -> Option<f32>;
}
