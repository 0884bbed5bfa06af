//! Does the head reproduce its labels? (paper, "Visual Traversability Estimation Model": the
//! alignment loss trains `cos(F_A, F_t)` towards `T_V`; Table I's 2-D mIoU with the paper's
//! +-2 std rule.)
//!
//! The paper-literal 2-D mIoU builds each terrain's band from the method's own predictions,
//! so a head that squeezes every terrain into 0.7-0.97, or even reverses their order, can
//! still score well. These figures compare the head with the target it is trained towards:
//!
//! * [`LabelStats`]: per terrain, mean and population std of the `T_V` labels of the
//!   method's training keyframes over the patches whose ground-truth majority terrain it is
//!   (`/gt/terrain_label` of the training log, [`super::probe::gt_patch_grids`]);
//! * [`Fidelity`] of a final prediction on the test world: per terrain `label_mean`,
//!   `label_std`, `prediction_mean`, `prediction_std`; `spearman_pred_label` and
//!   `spearman_pred_truth` over the terrains' means (against their label means, and against
//!   the ground truth `1 - u`); `mae_pred_label` = mean over terrains of |prediction mean -
//!   label mean|; `miou_2d_label_band`: a pixel of terrain `k` lies in `M_k` when its
//!   prediction is within `label_mean_k +- 2 label_std_k` ([`miou_2d_in_bands`]).
//!
//! Terrains enter the label figures when they are in the test world and have labelled
//! training patches; `spearman_pred_truth` takes every test terrain with a prediction.

use std::collections::BTreeMap;

use serde::Serialize;

use cotrate_core::metrics::spearman;
use cotrate_core::vision::{label_moments, miou_2d_in_bands, Miou2d};
use cotrate_sim::terrain::TERRAINS;

use super::TrainFrame;

/// `T_V` statistics per terrain id (NaN where a terrain has no labelled patch).
#[derive(Debug, Clone)]
pub struct LabelStats {
    pub mean: [f64; 256],
    pub std: [f64; 256],
    pub count: [u64; 256],
}

impl LabelStats {
    /// Over the labelled patches of `frames` with a ground-truth grid in `gts` (majority
    /// terrain per patch, keyed by stamp in ms; frames without one are skipped).
    pub fn from_frames(frames: &[TrainFrame], gts: &BTreeMap<i64, Vec<u32>>) -> LabelStats {
        let (mut values, mut terrains) = (Vec::new(), Vec::new());
        for f in frames {
            let ms = (f.frame.stamp * 1000.0).round() as i64;
            let Some((_, gt)) = gts.range(ms - 1..=ms + 1).next() else {
                continue;
            };
            for (&t, &g) in f.frame.t_v.iter().zip(gt) {
                if (g as usize) < TERRAINS.len() {
                    values.push(t);
                    terrains.push(g as u8);
                }
            }
        }
        let (mean, std, count) = label_moments(&values, &terrains);
        LabelStats { mean, std, count }
    }

    /// `label_mean_k +- 2 label_std_k` per terrain (NaN without labels).
    pub fn bands(&self) -> [[f64; 2]; 256] {
        let mut b = [[f64::NAN; 2]; 256];
        for (k, band) in b.iter_mut().enumerate() {
            if self.count[k] > 0 {
                *band = [
                    self.mean[k] - 2.0 * self.std[k],
                    self.mean[k] + 2.0 * self.std[k],
                ];
            }
        }
        b
    }
}

/// One terrain's label and prediction (exact keys).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TerrainFidelity {
    pub label_mean: f64,
    pub label_std: f64,
    pub prediction_mean: f64,
    pub prediction_std: f64,
}

/// The label figures of one prediction (exact keys, see the module docs).
#[derive(Debug, Clone, Serialize)]
pub struct Fidelity {
    pub label_fidelity: BTreeMap<String, TerrainFidelity>,
    pub spearman_pred_label: f64,
    pub spearman_pred_truth: f64,
    pub mae_pred_label: f64,
    pub miou_2d_label_band: f64,
}

impl Fidelity {
    /// The figures of a prediction whose paper-literal score is `own` (its per-terrain
    /// means and stds) and whose label-band score is `banded`; `truth[k]` is `1 - u_k`.
    pub fn new(own: &Miou2d, banded: &Miou2d, labels: &LabelStats, truth: &[f64]) -> Fidelity {
        let mut label_fidelity = BTreeMap::new();
        let (mut pred, mut lab, mut pred_all, mut truth_all) = (vec![], vec![], vec![], vec![]);
        for (k, t) in TERRAINS.iter().enumerate() {
            if !own.mean[k].is_finite() {
                continue;
            }
            if let Some(&u) = truth.get(k) {
                pred_all.push(own.mean[k]);
                truth_all.push(u);
            }
            if labels.count[k] == 0 {
                continue;
            }
            pred.push(own.mean[k]);
            lab.push(labels.mean[k]);
            label_fidelity.insert(
                t.name.to_string(),
                TerrainFidelity {
                    label_mean: labels.mean[k],
                    label_std: labels.std[k],
                    prediction_mean: own.mean[k],
                    prediction_std: own.std[k],
                },
            );
        }
        let mae = pred
            .iter()
            .zip(&lab)
            .map(|(p, l)| (p - l).abs())
            .sum::<f64>()
            / pred.len().max(1) as f64;
        Fidelity {
            label_fidelity,
            spearman_pred_label: spearman(&pred, &lab),
            spearman_pred_truth: spearman(&pred_all, &truth_all),
            mae_pred_label: if pred.is_empty() { f64::NAN } else { mae },
            miou_2d_label_band: banded.miou,
        }
    }

    /// The means over several heads' figures (per terrain too); NaN where none has one.
    pub fn mean(runs: &[Fidelity]) -> Fidelity {
        let avg = |f: &dyn Fn(&Fidelity) -> f64| {
            let v: Vec<f64> = runs.iter().map(f).filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let names = runs.first().map(|r| r.label_fidelity.keys().cloned());
        let label_fidelity = names
            .into_iter()
            .flatten()
            .map(|n| {
                let field = |g: fn(&TerrainFidelity) -> f64| {
                    avg(&|r: &Fidelity| r.label_fidelity.get(&n).map_or(f64::NAN, g))
                };
                let t = TerrainFidelity {
                    label_mean: field(|t| t.label_mean),
                    label_std: field(|t| t.label_std),
                    prediction_mean: field(|t| t.prediction_mean),
                    prediction_std: field(|t| t.prediction_std),
                };
                (n, t)
            })
            .collect();
        Fidelity {
            label_fidelity,
            spearman_pred_label: avg(&|r| r.spearman_pred_label),
            spearman_pred_truth: avg(&|r| r.spearman_pred_truth),
            mae_pred_label: avg(&|r| r.mae_pred_label),
            miou_2d_label_band: avg(&|r| r.miou_2d_label_band),
        }
    }
}

/// The label-band score of the test set's current predictions.
pub fn label_band_miou(values: &[f32], labels: &[u8], stats: &LabelStats) -> Miou2d {
    miou_2d_in_bands(values, labels, &stats.bands())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cotrate_core::vision::{miou_2d, LabelledFrame};

    #[test]
    fn a_squeezed_head_keeps_its_own_miou_but_not_its_label_figures() {
        // Two training frames of 4 patches: terrain 0 labelled 0.9, terrain 3 labelled 0.1.
        let mut frames = Vec::new();
        for (i, s) in [1.0, 2.0].into_iter().enumerate() {
            let mut f = LabelledFrame::new(4, 1);
            f.stamp = s;
            f.t_v = vec![0.9, 0.9, 0.1, f32::NAN];
            frames.push(TrainFrame {
                frame: f,
                reference: i == 0,
                increment: 0,
                augmented: Vec::new(),
            });
        }
        let gts: BTreeMap<i64, Vec<u32>> =
            [(1000, vec![0, 0, 3, 3]), (2000, vec![0, 0, 3, 3])].into();
        let stats = LabelStats::from_frames(&frames, &gts);
        assert_eq!((stats.count[0], stats.count[3]), (4, 2));
        assert!((stats.mean[0] - 0.9).abs() < 1e-6 && stats.std[0] < 1e-6);
        // Test pixels: terrain 0 predicted 0.95, terrain 3 predicted 0.85 (order kept, squeezed).
        let labels = [0u8, 0, 3, 3];
        let values = [0.95f32, 0.95, 0.85, 0.85];
        let own = miou_2d(&values, &labels);
        assert_eq!(own.miou, 1.0);
        let banded = label_band_miou(&values, &labels, &stats);
        assert_eq!(banded.miou, 0.0);
        let mut truth = vec![f64::NAN; TERRAINS.len()];
        (truth[0], truth[3]) = (1.0, 0.2);
        let f = Fidelity::new(&own, &banded, &stats, &truth);
        assert!((f.spearman_pred_label - 1.0).abs() < 1e-9);
        assert!((f.spearman_pred_truth - 1.0).abs() < 1e-9);
        // |0.95 - 0.9| and |0.85 - 0.1|.
        assert!(
            (f.mae_pred_label - (0.05 + 0.75) / 2.0).abs() < 1e-6,
            "{f:?}"
        );
        let asphalt = &f.label_fidelity[TERRAINS[0].name];
        assert!((asphalt.prediction_mean - 0.95).abs() < 1e-6);
        let m = Fidelity::mean(&[f.clone(), f]);
        assert!((m.mae_pred_label - (0.05 + 0.75) / 2.0).abs() < 1e-6);
    }
}
