//! Channel study of a labelled log (the diagnostic behind the profiles' `vae_channels`
//! choices): per channel, each terrain's mean in units of the base terrains' standard
//! deviation, and the Pearson correlation of those means with the ground-truth effort.
//! Channels whose value drifts with time or place rather than with what the robot feels
//! (heading, heating, battery sag) show large shifts uncorrelated with effort.
//!
//! `cargo run --release -p cotrate --example channel_study -- LOG.mcap PROFILE [BASE]`

use anyhow::{bail, Result};
use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;
use cotrate_core::metrics::{mean_std, pearson};
use cotrate_core::sync::sync_streams;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        bail!("usage: channel_study LOG.mcap PROFILE [BASE]");
    }
    let profile = load_profile(&args[2])?;
    let base: usize = args.get(3).map_or(Ok(3), |b| b.parse())?;
    let log = read_labelled_log(std::path::Path::new(&args[1]), &profile)?;
    let s = profile.s();
    // Per terrain (visit order): all valid synced rows.
    let mut rows: Vec<Vec<f32>> = vec![Vec::new(); log.visit_order.len()];
    for run in &log.runs {
        let Some(k) = log.visit_order.iter().position(|t| *t == run.terrain) else {
            eprintln!(
                "run of `{}` is not in the visit order {:?}",
                run.terrain, log.visit_order
            );
            continue;
        };
        let synced = sync_streams(&profile, &run.streams)?;
        for (r, ok) in synced.rows.chunks_exact(s).zip(&synced.valid) {
            if *ok {
                rows[k].extend_from_slice(r);
            }
        }
    }
    let col = |k: usize, c: usize| -> Vec<f32> { rows[k].chunks_exact(s).map(|r| r[c]).collect() };
    let effort: Vec<f32> = log
        .visit_order
        .iter()
        .map(|t| log.effort.get(t).copied().unwrap_or(f64::NAN) as f32)
        .collect();
    println!("terrains: {:?}", log.visit_order);
    println!("effort:   {:?}", effort);
    println!(
        "{:<24} {:>7} {:>7}  shift per terrain (base sd units)",
        "channel", "r_eff", "r_|z|"
    );
    for (c, ch) in profile.channels.iter().enumerate() {
        let base_vals: Vec<f32> = (0..base.min(rows.len())).flat_map(|k| col(k, c)).collect();
        let (m, sd) = mean_std(&base_vals);
        let sd = sd.max(1e-6);
        let z: Vec<f32> = (0..rows.len())
            .map(|k| (mean_std(&col(k, c)).0 - m) / sd)
            .collect();
        let za: Vec<f32> = z.iter().map(|v| v.abs()).collect();
        let zs: Vec<String> = z.iter().map(|v| format!("{v:6.1}")).collect();
        println!(
            "{:<24} {:7.2} {:7.2}  {}",
            ch.name,
            pearson(&z, &effort),
            pearson(&za, &effort),
            zs.join(" ")
        );
    }
    Ok(())
}
