//! Latent study of a labelled log: base-train the score VAE on the first BASE terrains of
//! the visit order (as `score-eval` does), then write every window's latent mean with its
//! terrain and ground-truth effort as CSV, to study the latent geometry behind the scores.
//!
//! `cargo run --release -p cotrate --example latent_study -- LOG.mcap PROFILE OUT.csv [BASE]`

use std::io::Write;

use anyhow::{bail, Result};
use cotrate::score_eval::{concat_windows, prepare_run};
use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;
use cotrate_core::learner::{Phase, VaeLearner};
use cotrate_core::normalize::RunningNorm;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        bail!("usage: latent_study LOG.mcap PROFILE OUT.csv [BASE]");
    }
    let profile = load_profile(&args[2])?;
    let base: usize = args.get(4).map_or(Ok(3), |b| b.parse())?;
    let log = read_labelled_log(std::path::Path::new(&args[1]), &profile)?;
    let runs = log
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| prepare_run(&profile, r, i as u32))
        .collect::<Result<Vec<_>, _>>()?;
    let base_terrains = &log.visit_order[..base];
    let s = profile.vae_s();
    let n: usize = runs.iter().map(|r| r.windows.len()).sum();
    let base_runs: Vec<_> = runs
        .iter()
        .filter(|r| base_terrains.contains(&r.terrain))
        .collect();
    let set = concat_windows(&profile, &base_runs)?;
    let mut norm = RunningNorm::new(s);
    for r in &base_runs {
        for (k, row) in r.vae_rows.chunks_exact(s).enumerate() {
            if r.valid[k] {
                norm.update(row);
            }
        }
    }
    norm.freeze();
    let mut learner = VaeLearner::with_threads(&profile, n.max(1), 0, 2)?;
    learner.set_norm(&norm);
    let rep = learner.learn(&set, Phase::Base)?;
    eprintln!("base: {} steps, last loss {:?}", rep.steps, rep.last);
    let reference: Vec<_> = runs
        .iter()
        .filter(|r| r.terrain == log.visit_order[0])
        .collect();
    learner.set_reference_from(&concat_windows(&profile, &reference)?)?;
    let mut out = std::io::BufWriter::new(std::fs::File::create(&args[3])?);
    let l = learner.shape().latent;
    write!(out, "terrain,effort,t")?;
    for j in 0..l {
        write!(out, ",z{j}")?;
    }
    writeln!(out)?;
    write!(out, "REFERENCE,0,0")?;
    for v in learner.reference().and_then(|r| r.mean()).unwrap_or(&[]) {
        write!(out, ",{v}")?;
    }
    writeln!(out)?;
    let mut mu = vec![0.0f32; l];
    for r in &runs {
        let e = log.effort.get(&r.terrain).copied().unwrap_or(f64::NAN);
        for k in 0..r.windows.len() {
            learner.encode(r.windows.window(k), &mut mu)?;
            write!(out, "{},{e},{}", r.terrain, r.windows.meta(k).t_end)?;
            for v in &mu {
                write!(out, ",{v}")?;
            }
            writeln!(out)?;
        }
    }
    Ok(())
}
