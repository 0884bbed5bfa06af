//! Rows of the ablation tables (paper, Tables "T_S and T_M", "components", "replay"; the
//! `cotrate ablate` command): a [`Variant`] is one of the evaluation's methods trained under
//! its own name with other settings: another score labelling its keyframes, other
//! `[vision]` settings for the replay that makes the keyframes (masks), or for the head's
//! training alone (replay knobs, cut-mix). Variants that share their keyframes share them:
//! the training log is replayed once per [`FrameKey`], and every variant's head is scored
//! on the same test set.

use cotrate_runtime::executive::labels::LabelSource;

use super::methods::{FrameSet, Method};

/// A method under its own name with other settings (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// The name its keys carry in `eval.json` (a method's own name for a plain method).
    pub name: String,
    pub method: Method,
    /// The score that labels the keyframes.
    pub labels: LabelSource,
    /// `[vision]` overrides (JSON values) of the training log's replay: the keyframes and
    /// their labels (footprints, masks).
    pub frames: Vec<(String, String)>,
    /// `[vision]` overrides of the head's training only (the keyframes are shared).
    pub head: Vec<(String, String)>,
}

impl Variant {
    /// `method` as `cotrate eval` runs it.
    pub fn of(method: Method) -> Variant {
        Variant {
            name: method.name().to_string(),
            method,
            labels: method.label_source(),
            frames: Vec::new(),
            head: Vec::new(),
        }
    }

    /// `method` under `name` with the head's overrides `head` (`key=value` pairs).
    pub fn head(name: &str, method: Method, head: &[(&str, &str)]) -> Variant {
        Variant {
            name: name.to_string(),
            head: pairs(head),
            ..Variant::of(method)
        }
    }

    /// `method` under `name` with the keyframes' overrides `frames` (`key=value` pairs).
    pub fn frames(name: &str, method: Method, frames: &[(&str, &str)]) -> Variant {
        Variant {
            name: name.to_string(),
            frames: pairs(frames),
            ..Variant::of(method)
        }
    }

    /// The keyframes this variant trains on.
    pub fn key(&self) -> FrameKey {
        FrameKey {
            other_robot: self.method.frames() == FrameSet::OtherRobot,
            labels: self.labels,
            vision: self.frames.clone(),
        }
    }
}

/// `key=value` pairs as owned strings.
pub fn pairs(kv: &[(&str, &str)]) -> Vec<(String, String)> {
    kv.iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// What makes a set of training keyframes: the robot's world or the other robot's, the
/// label source, the replay's `[vision]` overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameKey {
    pub other_robot: bool,
    pub labels: LabelSource,
    pub vision: Vec<(String, String)>,
}

impl FrameKey {
    /// This robot's world labelled by its VAE, the bundled settings.
    pub fn vae() -> FrameKey {
        FrameKey {
            other_robot: false,
            labels: LabelSource::Vae,
            vision: Vec::new(),
        }
    }

    /// The `eval.json` timing key of its replay (`train_log_s` for [`FrameKey::vae`],
    /// `train_log_traction_s`, `train_log_other_s`, ...).
    pub fn timing_key(&self) -> String {
        let mut key = String::from("train_log");
        if self.other_robot {
            key.push_str("_other");
        }
        if self.labels != LabelSource::Vae {
            key.push('_');
            key.push_str(self.labels.name());
        }
        for (k, v) in &self.vision {
            key.push_str(&format!("_{k}={v}"));
        }
        key + "_s"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_share_keyframes_unless_their_labels_or_masks_differ() {
        let cotrate = Variant::of(Method::Cotrate);
        let no_fcm = Variant::head("no-fcm", Method::Cotrate, &[("cut_mix_fraction", "0")]);
        assert_eq!(cotrate.key(), no_fcm.key());
        assert_eq!(cotrate.key(), FrameKey::vae());
        assert_eq!(cotrate.key().timing_key(), "train_log_s");
        let wvn = Variant::of(Method::WvnTraction);
        assert_eq!(wvn.key().timing_key(), "train_log_traction_s");
        assert_eq!(
            Variant::of(Method::ZeroShot).key().timing_key(),
            "train_log_other_s"
        );
        let torque = Variant {
            labels: LabelSource::Torque,
            ..Variant::of(Method::Cotrate)
        };
        assert_ne!(torque.key(), cotrate.key());
        let footprint = Variant {
            frames: pairs(&[("mask_threshold", "0.9999")]),
            ..Variant::of(Method::Cotrate)
        };
        assert_eq!(
            footprint.key().timing_key(),
            "train_log_mask_threshold=0.9999_s"
        );
    }
}
