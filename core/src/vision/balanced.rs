//! A class-balanced reservoir for `B^R` (paper, "Continual Terrain Learning", `B^R` from
//! `B^R u B^T` every `t_b`; a deviation from its furthest-point sampling,
//! `vision.replay_selection = "balanced"`).
//!
//! The stream of labelled features is imbalanced in time: the reference terrain fills the
//! first minutes, and a terrain met late gets a few dozen frames. A plain reservoir keeps
//! each terrain in proportion to its frames, so the last ones hold a few `B^R` slots each.
//! [`LabelBalance`] is class-balanced reservoir sampling (CBRS: Chrysakis and Moens, "Online
//! Continual Learning from Imbalanced Data", ICML 2020) with no terrain labels: the class of
//! a feature is the tenth of `[0, 1]` its `T_V` falls in ([`label_bin`]). While `B^R` has
//! room every feature enters. Once it is full, a feature of a class that has never been the
//! largest in `B^R` replaces a random member of the largest class; a feature of such a
//! "full" class replaces a random member of its own class with probability
//! `held / seen` (a reservoir within the class). Draws are hashes the caller passes, so the
//! selection is deterministic. Fixed-size counters: nothing is allocated.

/// Classes: `T_V` in tenths.
pub const LABEL_BINS: usize = 10;

/// The class of a feature with label `t_v` (clamped to [0, 1]; the top bin holds 1.0).
pub fn label_bin(t_v: f32) -> usize {
    ((t_v.clamp(0.0, 1.0) * LABEL_BINS as f32) as usize).min(LABEL_BINS - 1)
}

/// Per-class counts of the stream and of `B^R`.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LabelBalance {
    /// Features of each class offered so far.
    seen: [u64; LABEL_BINS],
    /// Members of each class in `B^R`.
    held: [usize; LABEL_BINS],
    /// Classes that have been the largest in a full `B^R`.
    full: [bool; LABEL_BINS],
}

impl LabelBalance {
    /// Members of each class in `B^R`.
    pub fn held(&self) -> &[usize; LABEL_BINS] {
        &self.held
    }

    /// The `B^R` slot the offered feature (label `t_v`) takes, or `None`; `labels` are the
    /// labels of the `filled` slots of `B^R` (of `capacity`), `draw` a well-mixed hash. The
    /// counts are updated as if the caller writes the feature into the slot.
    pub fn slot(
        &mut self,
        labels: &[f32],
        filled: usize,
        capacity: usize,
        t_v: f32,
        draw: u64,
    ) -> Option<usize> {
        let c = label_bin(t_v);
        self.seen[c] += 1;
        if filled < capacity {
            self.held[c] += 1;
            return Some(filled);
        }
        let largest = self.held.iter().copied().max().unwrap_or(0);
        for (full, &held) in self.full.iter_mut().zip(&self.held) {
            *full |= held == largest;
        }
        let (victim, k) = if self.full[c] {
            // A reservoir within the class: keep with probability held / seen.
            let u = draw % self.seen[c];
            if u >= self.held[c] as u64 {
                return None;
            }
            (c, u as usize)
        } else {
            let b = self.held.iter().position(|&h| h == largest).unwrap_or(0);
            (b, (draw >> 32) as usize % self.held[b].max(1))
        };
        let slot = labels[..filled]
            .iter()
            .enumerate()
            .filter(|(_, &l)| label_bin(l) == victim)
            .nth(k)
            .map(|(j, _)| j)?;
        self.held[victim] -= 1;
        self.held[c] += 1;
        Some(slot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mix(x: u64) -> u64 {
        let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn vision_balanced_reservoir_gives_a_rare_late_class_its_share() {
        // 9000 features of label 0.95, then 300 of 0.42 and 300 of 0.71: a reservoir of 60
        // would hold about 2 of each late class; the balanced one holds 20 of each.
        let cap = 60;
        let mut labels = vec![f32::NAN; cap];
        let mut filled = 0;
        let mut balance = LabelBalance::default();
        let stream = std::iter::repeat_n(0.95f32, 9000)
            .chain(std::iter::repeat_n(0.42, 300))
            .chain(std::iter::repeat_n(0.71, 300));
        for (n, t) in stream.enumerate() {
            if let Some(s) = balance.slot(&labels, filled, cap, t, mix(n as u64 + 1)) {
                if s == filled {
                    filled += 1;
                }
                labels[s] = t;
            }
        }
        let count = |b: usize| labels.iter().filter(|&&l| label_bin(l) == b).count();
        assert_eq!(filled, cap);
        assert_eq!([count(9), count(4), count(7)], [20, 20, 20]);
        let held = balance.held();
        assert_eq!(
            [held[9], held[4], held[7]],
            [20, 20, 20],
            "counts match B^R"
        );
        assert_eq!([label_bin(0.0), label_bin(0.42), label_bin(1.0)], [0, 4, 9]);
    }

    #[test]
    fn vision_balanced_reservoir_is_a_reservoir_within_a_class() {
        // One class only: every feature is kept with probability cap / seen, as a reservoir.
        let cap = 50;
        let mut labels = vec![f32::NAN; cap];
        let mut slots = vec![0usize; cap];
        let mut filled = 0;
        let mut balance = LabelBalance::default();
        let mut kept_from_second_half = 0;
        for n in 0..1000u64 {
            if let Some(s) = balance.slot(&labels, filled, cap, 0.5, mix(n + 1)) {
                if s == filled {
                    filled += 1;
                }
                labels[s] = 0.5;
                slots[s] = n as usize;
            }
        }
        for &n in &slots {
            kept_from_second_half += usize::from(n >= 500);
        }
        // Uniform over the stream: 25 expected from the second half (sd ~3.5).
        assert!(
            (15..=35).contains(&kept_from_second_half),
            "{kept_from_second_half}"
        );
    }
}
