//! `cotrate ablate --table losses` (paper, "Ablation Studies", the score VAE's loss sets):
//! the score-quality protocol ([`crate::score_eval`]) with the VAE trained on REC alone, with
//! KL added, then VIC, then INC (the full VAE), on the simulated continual world of the robot
//! (`seconds` long, proprioception only) and, for Husky, on the BorealTC runs. A loss is
//! removed by its weight: `alpha` (KL) and `gamma` (VIC) set to 0, INC switched off
//! (`[vae] inc = false`); REC keeps its `beta`. Every other setting is the robot's profile.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{cell, paper, write, AblateOptions};
use crate::score_eval::{evaluate, prepare_run, EvalConfig, PreparedRun, SourceKind};
use cotrate_adapters::csv_runs::read_csv_runs;
use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;
use cotrate_core::profile::{Profile, VaeSpec};
use cotrate_runtime::RuntimeError;
use cotrate_sim::{Robot, Scenario, SimConfig};

/// The loss sets, in the paper's order.
pub const LOSS_SETS: [&str; 4] = ["REC", "+ KL", "+ VIC", "+ INC"];

/// `spec` with only the losses of `set` (one of [`LOSS_SETS`]).
pub fn with_losses(spec: &VaeSpec, set: &str) -> VaeSpec {
    let k = LOSS_SETS.iter().position(|s| *s == set).unwrap_or(3);
    VaeSpec {
        alpha: if k >= 1 { spec.alpha } else { 0.0 },
        gamma: if k >= 2 { spec.gamma } else { 0.0 },
        inc: k >= 3 && spec.inc,
        ..spec.clone()
    }
}

/// One loss set on one dataset.
#[derive(Debug, Clone, Serialize)]
pub struct LossRow {
    pub data: String,
    pub losses: String,
    pub pairwise_overlap: f64,
    pub average_range: f64,
    pub stability: f64,
    pub pearson_effort: f64,
}

/// `ablation-losses.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LossTable {
    pub robot: String,
    pub seed: u64,
    pub sim_seconds: f64,
    pub rows: Vec<LossRow>,
}

/// A dataset of the protocol: its name, profile, prepared runs and settings.
struct Dataset {
    name: String,
    profile: Profile,
    runs: Vec<PreparedRun>,
    cfg: EvalConfig,
}

fn prepare(
    profile: &Profile,
    runs: &[cotrate_adapters::csv_runs::LabelledRun],
) -> Result<Vec<PreparedRun>, RuntimeError> {
    runs.iter()
        .enumerate()
        .map(|(i, r)| prepare_run(profile, r, i as u32))
        .collect()
}

fn sim_dataset(opts: &AblateOptions, log: &Path) -> Result<Dataset, RuntimeError> {
    let sim = SimConfig::proprio_only(
        opts.robot,
        Scenario::Continual,
        opts.world_seconds,
        opts.seed,
        1.0,
    );
    cotrate_sim::simulate(&sim, log, &mut |_| {}).map_err(|e| RuntimeError::Eval {
        reason: format!("simulating the continual world: {e}"),
    })?;
    let profile = load_profile(crate::eval::robot_profile(opts.robot))?;
    let l = read_labelled_log(log, &profile)?;
    let runs = prepare(&profile, &l.runs)?;
    let _ = std::fs::remove_file(log);
    Ok(Dataset {
        name: format!("{}-sim continual world {}", opts.robot.name(), opts.seed),
        cfg: EvalConfig {
            order: l.visit_order,
            base: 3,
            reference: "asphalt".into(),
            source: SourceKind::Vae,
            seed: opts.seed,
            effort: Some(l.effort),
        },
        profile,
        runs,
    })
}

fn borealtc_dataset(dir: &Path, seed: u64) -> Result<Dataset, RuntimeError> {
    let profile = load_profile("husky-borealtc")?;
    let runs = read_csv_runs(dir, &profile)?;
    if runs.is_empty() {
        return Err(RuntimeError::Eval {
            reason: format!("{}: no BorealTC runs", dir.display()),
        });
    }
    let runs = prepare(&profile, &runs)?;
    let order = ["ASPHALT", "FLOORING", "SANDY_LOAM", "SNOW", "ICE"];
    Ok(Dataset {
        name: "BorealTC".into(),
        cfg: EvalConfig {
            order: order.map(String::from).to_vec(),
            base: 3,
            reference: "ASPHALT".into(),
            source: SourceKind::Vae,
            seed,
            effort: None,
        },
        profile,
        runs,
    })
}

/// Runs the table (see the module docs); `progress(stage, fraction)`.
pub fn run_losses(
    opts: &AblateOptions,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<LossTable, RuntimeError> {
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| RuntimeError::Io {
        path: opts.out_dir.clone(),
        source,
    })?;
    progress("simulate", 0.0);
    let mut data = vec![sim_dataset(opts, &opts.out_dir.join("losses-world.mcap"))?];
    if let (Robot::Husky, Some(dir)) = (opts.robot, &opts.borealtc) {
        data.push(borealtc_dataset(dir, opts.seed)?);
    }
    let mut rows = Vec::new();
    let total = (data.len() * LOSS_SETS.len()) as f64;
    for d in &data {
        for set in LOSS_SETS {
            let what = format!("{} {set}", d.name);
            let done = rows.len() as f64;
            let mut profile = d.profile.clone();
            profile.vae = with_losses(&d.profile.vae, set);
            let r = evaluate(&profile, &d.runs, &d.cfg, &mut |i, n| {
                progress(&what, (done + i as f64 / n.max(1) as f64) / total)
            })?;
            rows.push(LossRow {
                data: d.name.clone(),
                losses: set.into(),
                pairwise_overlap: r.pairwise_overlap,
                average_range: r.average_range,
                stability: r.stability,
                pearson_effort: r.pearson_effort,
            });
        }
    }
    let table = LossTable {
        robot: opts.robot.name().into(),
        seed: opts.seed,
        sim_seconds: opts.world_seconds,
        rows,
    };
    let base = opts.out_dir.join("ablation-losses");
    let json = serde_json::to_string_pretty(&table).map_err(|e| RuntimeError::Eval {
        reason: e.to_string(),
    })?;
    write(base.with_extension("json"), json + "\n")?;
    write(base.with_extension("md"), losses_md(&table))?;
    Ok(table)
}

/// The markdown: ours per dataset and loss set, the paper's `S_i` (Spot) or `H_i` (Husky)
/// beside.
pub fn losses_md(t: &LossTable) -> String {
    let husky = t.robot == "husky";
    let mut s = format!(
        "# Ablation `losses`: {} seed {}, the score-quality protocol\n\n\
         Paper columns: its {} loss table. Correlation is Pearson with minus effort.\n\n\
         | data | losses | overlap | range | stability | correlation | paper overlap | \
         paper range | paper stability | paper correlation |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        t.robot,
        t.seed,
        if husky { "H_i" } else { "S_i" }
    );
    for r in &t.rows {
        let p = paper::loss_row(husky, &r.losses);
        s.push_str(&format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |\n",
            r.data,
            r.losses,
            r.pairwise_overlap,
            r.average_range,
            r.stability,
            r.pearson_effort,
            cell(p.map(|p| p.overlap), 2),
            cell(p.map(|p| p.range), 2),
            cell(p.map(|p| p.stability), 2),
            cell(p.map(|p| p.correlation), 2)
        ));
    }
    s
}

/// The default BorealTC folder beside the repository, if present.
pub fn default_borealtc() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/borealtc");
    p.is_dir().then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_loss_set_adds_one_loss() {
        let full = VaeSpec::default();
        let rec = with_losses(&full, "REC");
        assert_eq!(
            (rec.alpha, rec.beta, rec.gamma, rec.inc),
            (0.0, full.beta, 0.0, false)
        );
        let kl = with_losses(&full, "+ KL");
        assert_eq!((kl.alpha, kl.gamma, kl.inc), (full.alpha, 0.0, false));
        let vic = with_losses(&full, "+ VIC");
        assert_eq!((vic.gamma, vic.inc), (full.gamma, false));
        assert_eq!(with_losses(&full, "+ INC"), full);
    }
}
