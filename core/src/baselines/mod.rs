//! Baseline score sources for the paper's score comparison (supplementary "score
//! comparison", Sec. V-D Tab. "score creation methods": vibration PSD, WVN traction, raw
//! torque), behind the same [`ScoreSource`] interface as the learned VAE score.
//!
//! Each consumes synchronised, *un-normalised* rows in the profile's channel order and emits
//! a cost (>= 0, higher = harder) every `window.stride` rows; turn costs into scores with
//! [`crate::score::CostCalibration`] fitted on the reference terrain.
//!
//! | source | module | cost |
//! |---|---|---|
//! | `vibration` | [`vibration`] | IMU z-acceleration PSD band power over 10.24 s |
//! | `traction` | [`traction`] | `1 - ` WVN traversability from the velocity-tracking error |
//! | `torque` | [`torque`] | mean `|current|` / `|effort|` over the stride |

pub mod torque;
pub mod traction;
pub mod vibration;

pub use torque::TorqueSource;
pub use traction::{TractionParams, TractionSource};
pub use vibration::{VibrationBand, VibrationSource};

use crate::profile::Profile;
use crate::source::ScoreSource;
use crate::CoreError;

/// Names accepted by [`baseline_by_name`].
pub const BASELINE_NAMES: [&str; 3] = ["vibration", "traction", "torque"];

/// Builds a baseline by its JSON name (`--source`), with default parameters.
pub fn baseline_by_name(
    name: &str,
    profile: &Profile,
) -> Result<Box<dyn ScoreSource + Send>, CoreError> {
    Ok(match name {
        "vibration" => Box::new(VibrationSource::new(profile)?),
        "traction" => Box::new(TractionSource::new(profile)?),
        "torque" => Box::new(TorqueSource::new(profile)?),
        _ => {
            return Err(CoreError::InvalidProfile {
                field: "source",
                reason: format!(
                    "unknown baseline `{name}` (known: {})",
                    BASELINE_NAMES.join(", ")
                ),
            })
        }
    })
}
