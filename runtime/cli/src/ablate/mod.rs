//! `cotrate ablate --table T`: the paper's ablation tables ("Ablation Studies": the label
//! source and the terrain masks `T_S`/`T_M`, the visual components, the replay settings
//! `t_r`, `|B^R|`, `t_b`; the score VAE's loss sets in [`losses`]) as commands. Each
//! navigation table is one [`crate::eval::all::run_all`] with the table's rows as
//! [`Variant`]s of the evaluation's methods: the continual world trains every row's head
//! (keyframes made once per label source or mask setting, backbone features of the drive
//! shared between rows), then euclidean, the oracle and every row drive E2, as the paper's
//! tables report. `DIR/ablation-TABLE.md` puts the paper's values beside ours,
//! `DIR/ablation-TABLE.json` holds ours with the row settings; rows whose parts are not in
//! this repository say so (`not built`, `needs weights`) and carry no number.
//!
//! The evaluation's `t_b` is rescaled to the keyframes of a short log
//! ([`crate::eval_vision::eval_profile`]); the `t_b` rows keep the paper's ratios (a tenth,
//! the default, ten times) around it.

pub mod losses;
pub mod paper;

use std::path::PathBuf;

use serde::Serialize;

use crate::eval::all::{run_all, AllOptions};
use crate::eval::EvalReport;
use crate::eval_vision::{self, Method, Variant};
use cotrate_core::profile::Profile;
use cotrate_runtime::executive::labels::LabelSource;
use cotrate_runtime::RuntimeError;
use cotrate_sim::{Robot, Scenario};

/// The tables `cotrate ablate` makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    Losses,
    LabelSource,
    Masks,
    Components,
    Replay,
}

impl Table {
    pub const ALL: [Table; 5] = [
        Table::Losses,
        Table::LabelSource,
        Table::Masks,
        Table::Components,
        Table::Replay,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Table::Losses => "losses",
            Table::LabelSource => "label-source",
            Table::Masks => "masks",
            Table::Components => "components",
            Table::Replay => "replay",
        }
    }

    pub fn parse(s: &str) -> Result<Table, RuntimeError> {
        Table::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| RuntimeError::Eval {
                reason: format!(
                    "unknown table `{s}` (known: {})",
                    Table::ALL.map(Table::name).join(", ")
                ),
            })
    }
}

/// How a row is produced.
#[derive(Debug, Clone)]
pub enum RowRun {
    Run(Variant),
    /// The part is not in this repository (what is missing).
    NotBuilt(&'static str),
    /// The part needs weights that cannot be fetched here.
    NeedsWeights(&'static str),
}

/// One row of a navigation table.
#[derive(Debug, Clone)]
pub struct Row {
    /// The row's label (the paper's where it has the row).
    pub label: &'static str,
    pub run: RowRun,
}

fn run(label: &'static str, v: Variant) -> Row {
    Row {
        label,
        run: RowRun::Run(v),
    }
}

fn labelled(name: &str, labels: LabelSource) -> Variant {
    Variant {
        name: name.to_string(),
        labels,
        ..Variant::of(Method::Cotrate)
    }
}

/// The rows of a navigation table; `t_b` is the evaluation's default replay interval.
pub fn rows(table: Table, t_b: usize) -> Vec<Row> {
    let ours = || run("ours", Variant::of(Method::Cotrate));
    let head =
        |name: &str, k: &str, v: String| Variant::head(name, Method::Cotrate, &[(k, v.as_str())]);
    match table {
        Table::Losses => Vec::new(),
        Table::LabelSource => vec![
            run(
                "vibration PSD",
                labelled("cotrate-vibration", LabelSource::Vibration),
            ),
            run(
                "WVN traction",
                labelled("cotrate-traction", LabelSource::Traction),
            ),
            run(
                "raw torque",
                labelled("cotrate-torque", LabelSource::Torque),
            ),
            ours(),
        ],
        Table::Masks => vec![
            Row {
                label: "Fast-SAM",
                run: RowRun::NeedsWeights("Fast-SAM"),
            },
            Row {
                label: "Stego",
                run: RowRun::NeedsWeights("Stego"),
            },
            // WVN's superpixels (SLIC, compactness 10) at WVN's size in patches: one per 16
            // patches (`slic_segments = 0`). Chosen on spot seed 100 against WVN's count of 200
            // superpixels per frame (at our 15 x 20 patches about one per patch): 2-D mIoU 20.5
            // against 18.7 %, effort 2.64 against 6.61 (footprint only 18.1 %, 6.45).
            run(
                "SLIC superpixels",
                Variant::frames("cotrate-slic", Method::Cotrate, &[("masks", "\"slic\"")]),
            ),
            // c just below 1: no patch joins a footprint and no two footprint patches
            // share a segment, so T_V is the footprint's own T_F.
            run(
                "footprint only (no mask)",
                Variant::frames(
                    "cotrate-footprint",
                    Method::Cotrate,
                    &[("mask_threshold", "0.9999")],
                ),
            ),
            ours(),
        ],
        Table::Components => vec![
            // A regression decoder: two 3x3 layers (the default's second is 1x1), T_V by MSE
            // on its first channel, no F_A and no replay. SGD at 1e-3: the cosine's 1e-2
            // diverges on an unnormalised output (spot seed 100: 1e-2 diverged, 1e-3 2-D mIoU
            // 13.1 %, 1e-4 10.5 %).
            run(
                "DeepLabv3-style head, MSE",
                Variant::head(
                    "regression-mse",
                    Method::NoReplay,
                    &[
                        ("head_loss", "\"regression\""),
                        ("head_kernels", "[3, 3]"),
                        ("lr", "1e-3"),
                    ],
                ),
            ),
            run("L_align", Variant::of(Method::NoReplay)),
            run(
                "+ L_replay",
                // L_replay on a map of replayed features alone, no cut-mix.
                head("cotrate-no-fcm", "replay_layout", "\"separate\"".into()),
            ),
            ours(),
        ],
        Table::Replay => {
            let tb = |f: f64| ((t_b as f64 * f).round() as usize).max(1).to_string();
            vec![
                run("t_r = 0", Variant::of(Method::NoReplay)),
                run("t_r = 1", Variant::of(Method::Cotrate)),
                run(
                    "t_r = 10",
                    head("cotrate-tr10", "replay_every", "10".into()),
                ),
                run(
                    "t_r = 100",
                    head("cotrate-tr100", "replay_every", "100".into()),
                ),
                run(
                    "|B^R| = 20",
                    head("cotrate-br20", "replay_features", "20".into()),
                ),
                // Set, not the profile's: spot-sim keeps 2000.
                run(
                    "|B^R| = 200",
                    head("cotrate-br200", "replay_features", "200".into()),
                ),
                run(
                    "|B^R| = 2000",
                    head("cotrate-br2000", "replay_features", "2000".into()),
                ),
                run(
                    "t_b = 10",
                    head("cotrate-tb-tenth", "replay_interval", tb(0.1)),
                ),
                run("t_b = 100", Variant::of(Method::Cotrate)),
                run(
                    "t_b = 1000",
                    head("cotrate-tb-tenfold", "replay_interval", tb(10.0)),
                ),
            ]
        }
    }
}

/// What `cotrate ablate` was asked.
#[derive(Debug, Clone)]
pub struct AblateOptions {
    pub table: Table,
    pub robot: Robot,
    pub seed: u64,
    pub out_dir: PathBuf,
    pub model: PathBuf,
    /// Length of the continual world (s).
    pub world_seconds: f64,
    /// Length of the E2 drive (s).
    pub drive_seconds: f64,
    pub head_seeds: usize,
    /// The BorealTC runs of the loss table's Husky row.
    pub borealtc: Option<PathBuf>,
}

/// One row of `ablation-TABLE.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RowResult {
    pub label: String,
    /// `run`, `not built: ...` or `needs weights: ...`.
    pub status: String,
    /// The method key of the row in `eval/eval.json` (run rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// Its settings beside the method's (`[vision]` overrides, label source).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settings: Option<serde_json::Value>,
    pub effort: Option<f64>,
    pub epl: Option<f64>,
    /// Share of the oracle's saving over euclidean on E2.
    pub capture: Option<f64>,
    pub miou_25d: Option<f64>,
    pub miou_2d: Option<f64>,
    /// Spearman of the head's per-terrain means against its labels'.
    pub spearman_pred_label: Option<f64>,
    /// Mean |prediction - label| per terrain.
    pub mae_pred_label: Option<f64>,
}

/// `ablation-TABLE.json` of a navigation table.
#[derive(Debug, Clone, Serialize)]
pub struct NavTable {
    pub table: String,
    pub robot: String,
    pub seed: u64,
    pub world_seconds: f64,
    pub drive_seconds: f64,
    pub env: String,
    pub euclidean_effort: f64,
    pub oracle_effort: f64,
    pub rows: Vec<RowResult>,
}

/// Runs a navigation table (see the module docs); `progress(stage, fraction)`.
pub fn run_nav_table(
    opts: &AblateOptions,
    profile: &Profile,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<NavTable, RuntimeError> {
    let t_b = eval_vision::eval_profile(opts.robot, opts.world_seconds)?
        .vision
        .replay_interval;
    let rows = rows(opts.table, t_b);
    let mut variants: Vec<Variant> = Vec::new();
    for r in &rows {
        if let RowRun::Run(v) = &r.run {
            if !variants.iter().any(|o| o.name == v.name) {
                variants.push(v.clone());
            }
        }
    }
    let all = AllOptions {
        robot: opts.robot,
        seed: opts.seed,
        out_dir: opts.out_dir.join("eval"),
        methods: vec!["euclidean".into(), "oracle".into()],
        model: opts.model.clone(),
        drive_seconds: opts.drive_seconds,
        world_seconds: opts.world_seconds,
        keep_logs: false,
        vision: Vec::new(),
        real_images: None,
        head_seeds: opts.head_seeds,
        variants,
        envs: vec![Scenario::E2],
    };
    let report = run_all(&all, profile, progress)?;
    let table = nav_table(opts, &rows, &report)?;
    write_nav(opts, &table)?;
    Ok(table)
}

fn nav_table(
    opts: &AblateOptions,
    rows: &[Row],
    report: &EvalReport,
) -> Result<NavTable, RuntimeError> {
    let env = "E2";
    let effort = |name: &str| {
        report
            .methods
            .get(name)
            .and_then(|m| m.envs.get(env))
            .map(|e| e.effort)
            .ok_or_else(|| RuntimeError::Eval {
                reason: format!("no {env} drive of `{name}`"),
            })
    };
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let mut row = RowResult {
            label: r.label.to_string(),
            status: "run".into(),
            method: None,
            settings: None,
            effort: None,
            epl: None,
            capture: None,
            miou_25d: None,
            miou_2d: None,
            spearman_pred_label: None,
            mae_pred_label: None,
        };
        match &r.run {
            RowRun::NotBuilt(what) => row.status = format!("not built: {what}"),
            RowRun::NeedsWeights(what) => row.status = format!("needs weights: {what}"),
            RowRun::Run(v) => {
                let m = report
                    .methods
                    .get(&v.name)
                    .ok_or_else(|| RuntimeError::Eval {
                        reason: format!("no result for `{}`", v.name),
                    })?;
                let e = m.envs.get(env);
                row.method = Some(v.name.clone());
                row.settings = Some(serde_json::json!({
                    "method": v.method.name(),
                    "labels": v.labels.name(),
                    "frames": v.frames,
                    "head": v.head,
                }));
                row.effort = e.map(|e| e.effort);
                row.epl = e.map(|e| e.epl);
                row.capture = e.and_then(|e| e.capture);
                row.miou_25d = e.and_then(|e| e.miou_25d);
                if let Some(vis) = &m.vision {
                    row.miou_2d = Some(vis.miou_2d);
                    row.spearman_pred_label = Some(vis.fidelity.spearman_pred_label);
                    row.mae_pred_label = Some(vis.fidelity.mae_pred_label);
                }
            }
        }
        out.push(row);
    }
    Ok(NavTable {
        table: opts.table.name().into(),
        robot: opts.robot.name().into(),
        seed: opts.seed,
        world_seconds: opts.world_seconds,
        drive_seconds: opts.drive_seconds,
        env: env.into(),
        euclidean_effort: effort("euclidean")?,
        oracle_effort: effort("oracle")?,
        rows: out,
    })
}

/// `x` with `digits`, `-` for none.
pub fn cell(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// The markdown of a navigation table: ours, then the paper's (Spot E2).
pub fn nav_md(t: &NavTable) -> String {
    let mut s = format!(
        "# Ablation `{}`: {} seed {}, {:.0} s continual world, {:.0} s drive of {}\n\n\
         Euclidean effort {:.3}, oracle {:.3} (this run's min-max effort scale). The paper's \
         columns are its Spot E2 values, its effort on its own scale.\n\n\
         | row | effort | EPL | capture | 2.5-D mIoU | 2-D mIoU | head Spearman vs labels | \
         head MAE vs labels | paper effort | paper EPL | paper 2.5-D | paper 2-D |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
        t.table,
        t.robot,
        t.seed,
        t.world_seconds,
        t.drive_seconds,
        t.env,
        t.euclidean_effort,
        t.oracle_effort
    );
    let pct = |x: Option<f64>| cell(x.map(|x| 100.0 * x), 2);
    for r in &t.rows {
        let p = paper::nav_row(&t.table, &r.label);
        let ours = if r.status == "run" {
            format!(
                "{} | {} | {} | {} | {} | {} | {}",
                cell(r.effort, 3),
                cell(r.epl, 3),
                cell(r.capture, 2),
                pct(r.miou_25d),
                pct(r.miou_2d),
                cell(r.spearman_pred_label, 2),
                cell(r.mae_pred_label, 3)
            )
        } else {
            format!("{} | | | | | |", r.status)
        };
        s.push_str(&format!(
            "| {} | {ours} | {} | {} | {} | {} |\n",
            r.label.replace('|', "\\|"),
            cell(p.and_then(|p| p.effort), 2),
            cell(p.and_then(|p| p.epl), 3),
            cell(p.map(|p| p.miou_25d), 2),
            cell(p.map(|p| p.miou_2d), 2)
        ));
    }
    s
}

fn write_nav(opts: &AblateOptions, t: &NavTable) -> Result<(), RuntimeError> {
    let base = opts.out_dir.join(format!("ablation-{}", t.table));
    let json = serde_json::to_string_pretty(t).map_err(|e| RuntimeError::Eval {
        reason: e.to_string(),
    })?;
    write(base.with_extension("json"), json + "\n")?;
    write(base.with_extension("md"), nav_md(t))
}

/// Writes `text` to `path`.
pub fn write(path: PathBuf, text: String) -> Result<(), RuntimeError> {
    std::fs::write(&path, text).map_err(|source| RuntimeError::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval_vision::variant::pairs;

    #[test]
    fn every_row_of_the_paper_has_its_values_and_names_are_unique_per_setting() {
        for table in Table::ALL {
            let rows = rows(table, 10);
            for r in &rows {
                assert!(
                    paper::nav_row(table.name(), r.label).is_some()
                        || r.label.starts_with("SLIC superpixels")
                        || r.label == "footprint only (no mask)",
                    "{} {}",
                    table.name(),
                    r.label
                );
            }
            // One name per distinct setting: rows sharing a name share the variant.
            for a in &rows {
                for b in &rows {
                    if let (RowRun::Run(x), RowRun::Run(y)) = (&a.run, &b.run) {
                        assert_eq!(x.name == y.name, x == y, "{} / {}", a.label, b.label);
                    }
                }
            }
        }
        let replay = rows(Table::Replay, 10);
        let tb: Vec<_> = replay
            .iter()
            .filter_map(|r| match &r.run {
                RowRun::Run(v) => v
                    .head
                    .first()
                    .filter(|(k, _)| k == "replay_interval")
                    .cloned(),
                _ => None,
            })
            .collect();
        assert_eq!(
            tb,
            pairs(&[("replay_interval", "1"), ("replay_interval", "100")])
        );
        assert_eq!(Table::parse("masks").unwrap(), Table::Masks);
        // A label with pipes stays one cell: 13 unescaped separators per row.
        let row = RowResult {
            label: "|B^R| = 20".into(),
            status: "run".into(),
            method: None,
            settings: None,
            effort: Some(1.0),
            epl: None,
            capture: None,
            miou_25d: None,
            miou_2d: None,
            spearman_pred_label: None,
            mae_pred_label: None,
        };
        let t = NavTable {
            table: "replay".into(),
            robot: "spot".into(),
            seed: 0,
            world_seconds: 1.0,
            drive_seconds: 1.0,
            env: "E2".into(),
            euclidean_effort: 1.0,
            oracle_effort: 0.5,
            rows: vec![row],
        };
        let md = nav_md(&t);
        let line = md.lines().last().unwrap();
        assert!(line.starts_with("| \\|B^R\\| = 20 | 1.000 |"), "{line}");
        assert_eq!(line.replace("\\|", "").matches('|').count(), 13, "{line}");
        assert!(line.ends_with("| 31.44 | 28.32 |"), "{line}");
        assert!(Table::parse("nope").is_err());
    }
}
