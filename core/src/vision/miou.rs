//! The 2-D mIoU of a traversability prediction (paper, "Experimental Settings", Table I:
//! "for each terrain we compute the mean and standard deviation of the prediction over its
//! ground-truth pixels; the predicted mask is every pixel within two standard deviations of
//! that mean, and the IoU is taken against the terrain's ground-truth mask").
//!
//! Exact definition, over paired `values` (the prediction, NaN = not predicted) and `labels`
//! (a terrain id per position; [`IGNORE_LABEL`] = no terrain), pooled over every position
//! given (one image or many, pixels or map cells alike):
//!
//! * `P_k` = positions with label `k` and a finite value; `mu_k`, `s_k` = mean and population
//!   standard deviation of the values over `P_k`;
//! * predicted mask `M_k` = positions with a finite value in `[mu_k - 2 s_k, mu_k + 2 s_k]`
//!   (any label, [`IGNORE_LABEL`] positions excluded);
//! * `IoU_k = |M_k n G_k| / |M_k u G_k|`, with `G_k` = all positions labelled `k` (a
//!   position of `k` without a prediction counts in the union, never in the intersection);
//! * `mIoU` = mean of `IoU_k` over the terrains with at least one finite value in `P_k`.
//!
//! A prediction that gives every terrain its own narrow band scores 1; a constant
//! prediction puts every pixel into every mask and scores the terrains' mean area share.
//! No allocation: the per-terrain sums live in fixed arrays (terrain ids are `u8`).

/// Label of positions that belong to no terrain (sky, outside the map).
pub const IGNORE_LABEL: u8 = u8::MAX;

/// Per-terrain IoU (NaN = terrain absent) and their mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Miou2d {
    pub iou: [f64; 256],
    /// `mu_k` and `s_k` of the prediction over each terrain's positions (NaN = absent).
    pub mean: [f64; 256],
    pub std: [f64; 256],
    /// Mean over the terrains present; NaN if none is.
    pub miou: f64,
    /// Terrains the mean is over.
    pub terrains: usize,
}

/// 2-D mIoU of `values` against `labels` (same length; the shorter one bounds the pairs).
pub fn miou_2d(values: &[f32], labels: &[u8]) -> Miou2d {
    let (mut m, n, gt) = statistics(values, labels);
    let mut bands = [[f64::NAN; 2]; 256];
    for (k, band) in bands.iter_mut().enumerate() {
        if n[k] > 0 {
            *band = [m.mean[k] - 2.0 * m.std[k], m.mean[k] + 2.0 * m.std[k]];
        }
    }
    band_iou(values, labels, &bands, &gt, &mut m);
    m
}

/// The 2-D mIoU with each terrain's band given by the caller: `bands[k] = [lo, hi]` (NaN =
/// no reference for `k`: its IoU is NaN and it is not in the mean), e.g. `mu_k +- 2 s_k` of
/// the labels the head was trained towards, so that a prediction that compresses or
/// reverses the terrains' ratings scores low (with its own bands it would not). `mean` and
/// `std` are the prediction's, as in [`miou_2d`]; the mean is over the terrains with a
/// finite value and a band.
pub fn miou_2d_in_bands(values: &[f32], labels: &[u8], bands: &[[f64; 2]; 256]) -> Miou2d {
    let (mut m, _, gt) = statistics(values, labels);
    band_iou(values, labels, bands, &gt, &mut m);
    m
}

/// Per label: mean and population standard deviation of the finite values (NaN where a
/// label has none) and how many there are; [`IGNORE_LABEL`] positions are skipped.
pub fn label_moments(values: &[f32], labels: &[u8]) -> ([f64; 256], [f64; 256], [u64; 256]) {
    let mut n = [0u64; 256];
    let mut sum = [0f64; 256];
    let mut sq = [0f64; 256];
    for (&v, &k) in values.iter().zip(labels) {
        if k != IGNORE_LABEL && v.is_finite() {
            let v = f64::from(v);
            n[k as usize] += 1;
            sum[k as usize] += v;
            sq[k as usize] += v * v;
        }
    }
    let (mut mean, mut std) = ([f64::NAN; 256], [f64::NAN; 256]);
    for k in 0..256 {
        if n[k] > 0 {
            let mu = sum[k] / n[k] as f64;
            mean[k] = mu;
            std[k] = (sq[k] / n[k] as f64 - mu * mu).max(0.0).sqrt();
        }
    }
    (mean, std, n)
}

/// `mu_k`, `s_k` of the values per label (in a [`Miou2d`] with no IoU yet), the finite
/// values and the positions per label.
fn statistics(values: &[f32], labels: &[u8]) -> (Miou2d, [u64; 256], [u64; 256]) {
    let (mean, std, n) = label_moments(values, labels);
    let mut gt = [0u64; 256];
    for &k in labels.iter().take(values.len()) {
        if k != IGNORE_LABEL {
            gt[k as usize] += 1;
        }
    }
    let m = Miou2d {
        iou: [f64::NAN; 256],
        mean,
        std,
        miou: f64::NAN,
        terrains: 0,
    };
    (m, n, gt)
}

/// IoU per terrain with a finite mean and band, and their mean, into `m`.
fn band_iou(
    values: &[f32],
    labels: &[u8],
    bands: &[[f64; 2]; 256],
    gt: &[u64; 256],
    m: &mut Miou2d,
) {
    let mut present = [0usize; 256];
    let mut terrains = 0;
    for (k, band) in bands.iter().enumerate() {
        if m.mean[k].is_finite() && band[0].is_finite() && band[1].is_finite() {
            present[terrains] = k;
            terrains += 1;
        }
    }
    let mut inter = [0u64; 256];
    let mut predicted = [0u64; 256];
    for (&v, &label) in values.iter().zip(labels) {
        if label == IGNORE_LABEL || !v.is_finite() {
            continue;
        }
        let v = f64::from(v);
        for &k in &present[..terrains] {
            if v >= bands[k][0] && v <= bands[k][1] {
                predicted[k] += 1;
                inter[k] += u64::from(label as usize == k);
            }
        }
    }
    let mut total = 0.0;
    for &k in &present[..terrains] {
        let union = predicted[k] + gt[k] - inter[k];
        m.iou[k] = inter[k] as f64 / union as f64;
        total += m.iou[k];
    }
    m.terrains = terrains;
    m.miou = if terrains == 0 {
        f64::NAN
    } else {
        total / terrains as f64
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vision_miou_separated_terrains_score_one() {
        // A 4 x 4 image: left half terrain 0 (values 0.9 +- 0.01), right half terrain 3
        // (0.1 +- 0.01), one sky pixel.
        let labels = [0, 0, 3, 3, 0, 0, 3, 3, 0, 0, 3, 3, 0, 0, 3, IGNORE_LABEL];
        let values: Vec<f32> = labels
            .iter()
            .enumerate()
            .map(|(i, &k)| if k == 0 { 0.9 } else { 0.1 } + 0.01 * (i % 2) as f32)
            .collect();
        let m = miou_2d(&values, &labels);
        assert_eq!((m.terrains, m.miou), (2, 1.0));
        assert_eq!((m.iou[0], m.iou[3]), (1.0, 1.0));
        assert!(m.iou[1].is_nan());
    }

    #[test]
    fn vision_miou_constant_prediction_scores_the_area_share() {
        // 6 pixels of terrain 1, 2 of terrain 2: every mask is all 8 pixels.
        let labels = [1, 1, 1, 1, 1, 1, 2, 2];
        let m = miou_2d(&[0.5; 8], &labels);
        assert!((m.iou[1] - 6.0 / 8.0).abs() < 1e-12 && (m.iou[2] - 2.0 / 8.0).abs() < 1e-12);
        assert!((m.miou - 0.5).abs() < 1e-12);
    }

    #[test]
    fn vision_miou_by_hand_with_overlap_and_missing_predictions() {
        // Terrain 0: values 0.0, 0.2 (mu 0.1, s 0.1: band [-0.1, 0.3]); terrain 1: values
        // 0.25, 0.75 (mu 0.5, s 0.25: band [0, 1]) and one unpredicted pixel.
        let labels = [0, 0, 1, 1, 1];
        let values = [0.0, 0.2, 0.25, 0.75, f32::NAN];
        let m = miou_2d(&values, &labels);
        // M_0 = {0, 1, 2 (0.25 in band)}: I = 2, U = 3.
        assert!((m.iou[0] - 2.0 / 3.0).abs() < 1e-12, "{}", m.iou[0]);
        // M_1 = {0, 1, 2, 3}: I = 2, G_1 = 3 (with the NaN pixel), U = 4 + 3 - 2 = 5.
        assert!((m.iou[1] - 2.0 / 5.0).abs() < 1e-12, "{}", m.iou[1]);
        assert!((m.mean[1] - 0.5).abs() < 1e-12 && (m.std[1] - 0.25).abs() < 1e-12);
        assert!((m.miou - (2.0 / 3.0 + 0.4) / 2.0).abs() < 1e-12);
        assert!(miou_2d(&[f32::NAN], &[0]).miou.is_nan());
    }

    #[test]
    fn vision_miou_in_label_bands_sees_a_compressed_ranking() {
        // Labels: terrain 0 at 0.9 +- 0.05, terrain 1 at 0.2 +- 0.05. A head that keeps the
        // order but squeezes both into 0.8-0.9 scores 1 with its own bands, not with the
        // labels'.
        let labels = [0, 0, 0, 0, 1, 1, 1, 1];
        let squeezed = [0.89, 0.9, 0.9, 0.91, 0.8, 0.8, 0.81, 0.79];
        assert_eq!(miou_2d(&squeezed, &labels).miou, 1.0);
        let mut bands = [[f64::NAN; 2]; 256];
        bands[0] = [0.8, 1.0];
        bands[1] = [0.1, 0.3];
        let m = miou_2d_in_bands(&squeezed, &labels, &bands);
        // M_0 = the 4 pixels of 0 and 3 of 1 (0.79 is outside [0.8, 1]): 4 / 7; M_1 = none.
        assert_eq!(m.terrains, 2);
        assert!((m.iou[0] - 4.0 / 7.0).abs() < 1e-12, "{:?}", &m.iou[..2]);
        assert_eq!(m.iou[1], 0.0);
        assert!((m.miou - 2.0 / 7.0).abs() < 1e-12);
        // A head that reproduces its labels scores 1; a terrain with no band is left out.
        let right = [0.9, 0.9, 0.88, 0.92, 0.2, 0.2, 0.18, 0.22];
        assert_eq!(miou_2d_in_bands(&right, &labels, &bands).miou, 1.0);
        bands[1] = [f64::NAN; 2];
        let one = miou_2d_in_bands(&right, &labels, &bands);
        assert_eq!((one.terrains, one.miou), (1, 1.0));
        assert!(one.iou[1].is_nan() && (one.mean[1] - 0.2).abs() < 1e-6);
    }
}
