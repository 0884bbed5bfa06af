//! `DIR/table.md`: the paper's Table I layout ("Experimental Settings", Table I): one row per
//! method with its training data, then effort E1-E3 (lower is better), EPL E1-E3 (lower),
//! 2.5-D mIoU E1-E3 (%, higher) and the 2-D mIoU over the test world (%, higher).
//!
//! As in the paper, the best value of a column is **bold** and the second best underlined
//! (`<u>..</u>`, which Markdown renderers show), among the methods that learn without the
//! test world's ground truth: the upper bounds `oracle` (label images), `label-oracle` (label
//! images painted with the training labels) and `joint` (all terrains at once) come first and
//! take no marks, as the paper's Joint row. A missing
//! value (no traversability layer, no visual model) is `-`.
//!
//! A second table, "Labels and capture", has per method whether its head reproduces its
//! labels ([`crate::eval_vision::fidelity`]) and the share of the oracle's saving over
//! euclidean its paths get per environment ([`super::EnvResult::capture`]). A third has the
//! paper's own Table I rows for the robot, and which of them ran here ([`super::paper`]).

use super::{EvalReport, MethodResult};

/// Rows in the paper's order (methods not in the report are skipped, unknown ones appended).
pub const ROW_ORDER: [&str; 12] = [
    "euclidean",
    "oracle",
    "label-oracle",
    "joint",
    "wvn",
    "wvn-traction",
    "i-most",
    "no-replay",
    "image-replay",
    "vae-replay",
    "cotrate",
    "zero-shot",
];

/// The rows that take no marks (upper bounds).
pub const UNRANKED: [&str; 3] = ["oracle", "label-oracle", "joint"];

/// Columns: effort, EPL and 2.5-D mIoU per environment, then 2-D mIoU.
const COLUMNS: usize = 10;
const ENVS: [&str; 3] = ["E1", "E2", "E3"];

/// The paper's training-data column: `S_i` continual on Spot, `H` joint on Husky, ...
fn training_data(method: &str, robot: &str) -> String {
    let (this, other) = if robot == "husky" {
        ("H", "S")
    } else {
        ("S", "H")
    };
    match method {
        "euclidean" => String::new(),
        "oracle" => "ground truth".into(),
        "label-oracle" => format!("ground truth, {this}_i labels"),
        "joint" => this.into(),
        "zero-shot" => format!("{other}_i"),
        _ => format!("{this}_i"),
    }
}

/// A column's value of one method, in the table's unit (mIoU in %).
fn values(m: &MethodResult) -> [Option<f64>; COLUMNS] {
    let mut v = [None; COLUMNS];
    for (k, env) in ENVS.iter().enumerate() {
        if let Some(e) = m.envs.get(*env) {
            v[k] = Some(e.effort);
            v[3 + k] = Some(e.epl);
            v[6 + k] = e.miou_25d.map(|x| 100.0 * x);
        }
    }
    v[9] = m.vision.as_ref().map(|x| 100.0 * x.miou_2d);
    v.map(|x| x.filter(|x| x.is_finite()))
}

/// Lower is better for effort and EPL.
fn lower_is_better(col: usize) -> bool {
    col < 6
}

fn format(col: usize, x: f64) -> String {
    match col {
        0..=2 => format!("{x:.2}"),
        3..=5 => format!("{x:.3}"),
        _ => format!("{x:.1}"),
    }
}

/// How a cell is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    None,
    Best,
    Second,
}

/// The marks of one column's values (`ranked[i]` false: the row takes no mark). Ties share
/// a mark; the second best is the best value strictly worse than the best.
pub fn marks(values: &[Option<f64>], ranked: &[bool], lower_better: bool) -> Vec<Mark> {
    let key = |x: f64| if lower_better { x } else { -x };
    let mut keys: Vec<f64> = values
        .iter()
        .zip(ranked)
        .filter_map(|(v, &r)| v.filter(|_| r).map(key))
        .collect();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    values
        .iter()
        .zip(ranked)
        .map(|(v, &r)| match v.filter(|_| r).map(key) {
            Some(k) if Some(&k) == keys.first() => Mark::Best,
            Some(k) if Some(&k) == keys.get(1) => Mark::Second,
            _ => Mark::None,
        })
        .collect()
}

/// The Markdown table of `report`.
pub fn table_md(report: &EvalReport) -> String {
    let mut names: Vec<&str> = ROW_ORDER
        .iter()
        .copied()
        .filter(|n| report.methods.contains_key(*n))
        .collect();
    names.extend(
        report
            .methods
            .keys()
            .map(String::as_str)
            .filter(|n| !ROW_ORDER.contains(n)),
    );
    let rows: Vec<[Option<f64>; COLUMNS]> =
        names.iter().map(|n| values(&report.methods[*n])).collect();
    let ranked: Vec<bool> = names.iter().map(|n| !UNRANKED.contains(n)).collect();
    let marks: Vec<Vec<Mark>> = (0..COLUMNS)
        .map(|c| {
            let col: Vec<Option<f64>> = rows.iter().map(|r| r[c]).collect();
            marks(&col, &ranked, lower_is_better(c))
        })
        .collect();
    let mut out = format!(
        "# Table I: {} seed {}\n\n\
         Effort and EPL lower is better, mIoU (%) higher; **bold** best, <u>underlined</u> \
         second best among the learned methods and euclidean (oracle and joint are upper \
         bounds, unmarked).\n\n\
         | method | training data | effort E1 | effort E2 | effort E3 | EPL E1 | EPL E2 | \
         EPL E3 | 2.5-D mIoU E1 | 2.5-D mIoU E2 | 2.5-D mIoU E3 | 2-D mIoU |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
        report.robot, report.seed
    );
    for (i, name) in names.iter().enumerate() {
        out.push_str(&format!(
            "| {name} | {} |",
            training_data(name, &report.robot)
        ));
        for (c, v) in rows[i].iter().enumerate() {
            let cell = match (v, marks[c][i]) {
                (None, _) => "-".to_string(),
                (Some(x), Mark::Best) => format!("**{}**", format(c, *x)),
                (Some(x), Mark::Second) => format!("<u>{}</u>", format(c, *x)),
                (Some(x), Mark::None) => format(c, *x),
            };
            out.push_str(&format!(" {cell} |"));
        }
        out.push('\n');
    }
    out.push_str(&fidelity_md(report, &names));
    out.push_str(&super::paper::paper_md(&report.robot, &|m| {
        report.methods.contains_key(m)
    }));
    out
}

/// The second table: does the head reproduce its labels, and how much of the oracle's
/// saving do its paths get (no marks; `-` where a method has no such figure).
fn fidelity_md(report: &EvalReport, names: &[&str]) -> String {
    let mut out = String::from(
        "\n## Labels and capture\n\n\
         Over the test world's terrains: Spearman of the mean prediction against the mean \
         label (`spearman_pred_label`) and against `1 - u` (`spearman_pred_truth`), mean \
         |prediction - label| (`mae_pred_label`), the 2-D mIoU (%) in the labels' +-2 std \
         bands beside the paper-literal one; per environment `capture` = (euclidean effort - \
         effort) / (euclidean effort - oracle effort). Effort: min-max `u` (easiest terrain \
         0, hardest 1).\n\n\
         | method | spearman pred-label | spearman pred-truth | MAE pred-label | \
         2-D mIoU label band | 2-D mIoU | capture E1 | capture E2 | capture E3 |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let cell = |x: Option<f64>, digits: usize| match x.filter(|x| x.is_finite()) {
        Some(x) => format!("{x:.digits$}"),
        None => "-".to_string(),
    };
    for name in names {
        let m = &report.methods[*name];
        let v = m.vision.as_ref();
        let f = v.map(|v| &v.fidelity);
        out.push_str(&format!(
            "| {name} | {} | {} | {} | {} | {} |",
            cell(f.map(|f| f.spearman_pred_label), 2),
            cell(f.map(|f| f.spearman_pred_truth), 2),
            cell(f.map(|f| f.mae_pred_label), 3),
            cell(f.map(|f| 100.0 * f.miou_2d_label_band), 1),
            cell(v.map(|v| 100.0 * v.miou_2d), 1),
        ));
        for env in ENVS {
            let c = m.envs.get(env).and_then(|e| e.capture);
            out.push_str(&format!(" {} |", cell(c, 2)));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::eval::{EnvResult, Timing};
    use crate::eval_vision::fidelity::Fidelity;
    use crate::eval_vision::MethodResult as Vision;

    fn method(effort: [f64; 3], miou_25d: Option<f64>, miou_2d: Option<f64>) -> MethodResult {
        let envs = ENVS
            .iter()
            .zip(effort)
            .map(|(e, u)| {
                let r = EnvResult {
                    effort: u,
                    epl: u / 40.0,
                    miou_25d,
                    paths: Vec::new(),
                    miou_2d: None,
                    iou_2d: None,
                    map: Default::default(),
                    capture: Some(0.5),
                };
                (e.to_string(), r)
            })
            .collect();
        let vision = miou_2d.map(|m| Vision {
            miou_2d: m,
            miou_2d_runs: vec![m],
            iou_2d: BTreeMap::new(),
            forgetting: Vec::new(),
            train_steps: 0,
            prediction_mean_std: BTreeMap::new(),
            align_loss_first_last: [0.0; 2],
            replay: None,
            replay_bytes: 0,
            miou_2d_label_band_runs: vec![m / 2.0],
            train_fit: [0.1, 0.9],
            train_spearman_pred_label: 0.9,
            fidelity: Fidelity {
                label_fidelity: BTreeMap::new(),
                spearman_pred_label: 0.9,
                spearman_pred_truth: 0.8,
                mae_pred_label: 0.05,
                miou_2d_label_band: m / 2.0,
            },
        });
        MethodResult { envs, vision }
    }

    #[test]
    fn table_has_every_row_in_order_and_marks_the_right_cells() {
        let mut methods = BTreeMap::new();
        methods.insert("euclidean".into(), method([20.0, 17.0, 19.0], None, None));
        methods.insert("oracle".into(), method([10.0, 10.0, 10.0], Some(0.9), None));
        methods.insert(
            "joint".into(),
            method([15.0, 15.0, 15.0], Some(0.8), Some(0.5)),
        );
        methods.insert(
            "cotrate".into(),
            method([18.0, 16.0, 17.5], Some(0.4), Some(0.2)),
        );
        methods.insert(
            "no-replay".into(),
            method([19.0, 16.5, 17.0], Some(0.3), Some(0.1)),
        );
        methods.insert(
            "zero-shot".into(),
            method([21.0, 18.0, 18.0], Some(0.5), Some(0.15)),
        );
        let report = EvalReport {
            robot: "spot".into(),
            seed: 0,
            backbone: None,
            methods,
            timing: Timing::default(),
            features: None,
            effort_scale: crate::eval::EFFORT_SCALE,
        };
        let md = table_md(&report);
        let (md, labels) = md.split_once("## Labels and capture").unwrap();
        // The second table: the label figures of the learned methods, capture for all.
        let cotrate = labels
            .lines()
            .find(|l| l.starts_with("| cotrate "))
            .unwrap();
        assert_eq!(
            cotrate,
            "| cotrate | 0.90 | 0.80 | 0.050 | 10.0 | 20.0 | 0.50 | 0.50 | 0.50 |"
        );
        let euclidean = labels
            .lines()
            .find(|l| l.starts_with("| euclidean "))
            .unwrap();
        assert_eq!(
            euclidean,
            "| euclidean | - | - | - | - | - | 0.50 | 0.50 | 0.50 |"
        );
        let rows: Vec<&str> = md
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
            .collect();
        let names: Vec<&str> = rows
            .iter()
            .map(|r| r.split('|').nth(1).unwrap().trim())
            .collect();
        assert_eq!(
            names,
            [
                "euclidean",
                "oracle",
                "joint",
                "no-replay",
                "cotrate",
                "zero-shot"
            ]
        );
        let cells = |name: &str| -> Vec<String> {
            let r = rows[names.iter().position(|n| *n == name).unwrap()];
            r.split('|').skip(2).map(|c| c.trim().to_string()).collect()
        };
        // Columns after the name: training data, effort E1..E3, EPL E1..E3, 2.5-D E1..E3, 2-D.
        let c = cells("cotrate");
        assert_eq!(c[0], "S_i");
        assert_eq!(c[1], "**18.00**"); // E1 effort: cotrate best, no-replay second
        assert_eq!(cells("no-replay")[1], "<u>19.00</u>");
        assert_eq!(c[2], "**16.00**");
        assert_eq!(c[3], "<u>17.50</u>"); // E3: no-replay 17.0 best
        assert_eq!(cells("no-replay")[3], "**17.00**");
        assert_eq!(c[4], "**0.450**"); // EPL follows effort
        assert_eq!(c[7], "<u>40.0</u>"); // 2.5-D: zero-shot 50 best, cotrate second
        assert_eq!(cells("zero-shot")[7], "**50.0**");
        assert_eq!(c[10], "**20.0**"); // 2-D: cotrate best, zero-shot second
        assert_eq!(cells("zero-shot")[10], "<u>15.0</u>");
        assert_eq!(cells("zero-shot")[0], "H_i");
        // Upper bounds are never marked though better; euclidean has no mIoU.
        assert!(
            !rows[1].contains("**") && !rows[1].contains("<u>"),
            "{}",
            rows[1]
        );
        assert!(
            !rows[2].contains("**") && !rows[2].contains("<u>"),
            "{}",
            rows[2]
        );
        assert_eq!(cells("euclidean")[7], "-");
        assert_eq!(cells("euclidean")[10], "-");
        assert_eq!(cells("euclidean")[1], "20.00");
    }

    #[test]
    fn marks_best_and_second_with_ties_and_unranked_rows() {
        let v = [Some(3.0), Some(1.0), Some(2.0), None, Some(1.0), Some(0.5)];
        let ranked = [true, true, true, true, true, false];
        let m = marks(&v, &ranked, true);
        use Mark::{Best, Second};
        let no = Mark::None;
        assert_eq!(m, vec![no, Best, Second, no, Best, no]);
        let m = marks(&v, &ranked, false);
        assert_eq!(m, vec![Best, no, Second, no, no, no]);
    }
}
