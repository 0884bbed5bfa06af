//! Navigation metrics (paper, "Experimental Settings"): path effort
//! `U = sum_i u_i ds_i` (`u_i` the normalised effort of the ground-truth terrain under
//! segment `i`, taken at its midpoint; `ds_i` its horizontal length), EPL = `U / length`,
//! and the 2.5-D segmentation mIoU with the paper's +-2 std rule.
//!
//! Segments over cells that are no terrain (rocks, walls: the grid's obstacle id) or outside
//! the grid take the highest effort of the table (1 when normalised) and are reported as
//! `obstacle_m`: a path the map let through a low rock pays for it.

use super::truth::GroundTruth;

/// Effort of one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathEffort {
    pub effort: f64,
    pub length_m: f64,
    /// Length over cells without a terrain effort (obstacles, outside the grid).
    pub obstacle_m: f64,
}

/// `U`, length and obstacle length of a polyline of points (m, `world`).
pub fn path_effort(points: &[[f64; 2]], gt: &GroundTruth) -> PathEffort {
    let worst = gt
        .terrain_ids()
        .map(|i| gt.effort_of(i))
        .fold(f64::NAN, f64::max);
    let mut out = PathEffort {
        effort: 0.0,
        length_m: 0.0,
        obstacle_m: 0.0,
    };
    for s in points.windows(2) {
        let ds = ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt();
        let mid = [0.5 * (s[0][0] + s[1][0]), 0.5 * (s[0][1] + s[1][1])];
        let u = gt.terrain_at(mid).map_or(f64::NAN, |id| gt.effort_of(id));
        let u = if u.is_finite() {
            u
        } else {
            out.obstacle_m += ds;
            worst
        };
        out.effort += u * ds;
        out.length_m += ds;
    }
    out
}

/// The 2.5-D segmentation mIoU: over the map cells with a finite traversability (centres
/// `centres`, values `trav`), for each terrain `k` present (a table terrain with at least one
/// cell) the predicted mask is the cells whose traversability lies within `mu_k +- 2 s_k`
/// (mean and std over the cells of `k`), IoU_k against the cells of `k`; the mean over the
/// terrains present. `None` when no cell has both a traversability and a terrain.
pub fn miou_25d(centres: &[[f64; 2]], trav: &[f32], gt: &GroundTruth) -> Option<f64> {
    let cells: Vec<(u8, f64)> = centres
        .iter()
        .zip(trav)
        .filter(|(_, t)| t.is_finite())
        .filter_map(|(c, &t)| {
            let id = gt.terrain_at(*c)?;
            gt.effort_of(id).is_finite().then_some((id, f64::from(t)))
        })
        .collect();
    let mut ious = Vec::new();
    for k in gt.terrain_ids() {
        let of_k: Vec<f64> = cells.iter().filter(|c| c.0 == k).map(|c| c.1).collect();
        if of_k.is_empty() {
            continue;
        }
        let n = of_k.len() as f64;
        let mu = of_k.iter().sum::<f64>() / n;
        let sd = (of_k.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / n).sqrt();
        let (lo, hi) = (mu - 2.0 * sd, mu + 2.0 * sd);
        let (mut inter, mut union) = (0usize, 0usize);
        for &(id, t) in &cells {
            let (pred, truth) = ((lo..=hi).contains(&t), id == k);
            inter += usize::from(pred && truth);
            union += usize::from(pred || truth);
        }
        ious.push(inter as f64 / union.max(1) as f64);
    }
    (!ious.is_empty()).then(|| ious.iter().sum::<f64>() / ious.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4 x 1 cells of 1 m: terrains 0, 0, 1, obstacle; effort 0.2 and 1.0.
    fn strip() -> GroundTruth {
        let mut effort = vec![f64::NAN; 256];
        effort[0] = 0.2;
        effort[1] = 1.0;
        GroundTruth {
            origin: [0.0, 0.0],
            resolution: 1.0,
            width: 4,
            height: 1,
            terrain: vec![0, 0, 1, super::super::truth::OBSTACLE_ID],
            names: vec![String::new(); 256],
            effort,
            goals: Vec::new(),
        }
    }

    #[test]
    fn effort_weighs_each_segment_by_its_terrain() {
        let gt = strip();
        let e = path_effort(&[[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [3.5, 0.5]], &gt);
        // 1 m on 0 (0.2), 1 m half 0 half 1 (midpoint at 2.0: terrain 1), 1 m into the rock.
        assert!((e.length_m - 3.0).abs() < 1e-12);
        assert!((e.effort - (0.2 + 1.0 + 1.0)).abs() < 1e-12, "{e:?}");
        assert!((e.obstacle_m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn miou_is_one_for_separable_terrains_and_drops_when_they_mix() {
        let gt = strip();
        let centres = [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [3.5, 0.5]];
        let sep = miou_25d(&centres, &[0.9, 0.9, 0.1, 0.5], &gt).unwrap();
        assert!((sep - 1.0).abs() < 1e-12, "{sep}");
        // Terrain 1 predicted like terrain 0: both masks cover all three cells.
        let mixed = miou_25d(&centres, &[0.9, 0.9, 0.9, f32::NAN], &gt).unwrap();
        assert!(
            (mixed - 0.5 * (2.0 / 3.0 + 1.0 / 3.0)).abs() < 1e-12,
            "{mixed}"
        );
        assert_eq!(miou_25d(&centres, &[f32::NAN; 4], &gt), None);
    }
}
