//! `cotrate`: the command-line program. Subcommands and JSON keys are a contract other tools
//! depend on (see README.md).

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use cotrate::executive::{ExecutiveConfig, Mode};
use cotrate::replay::{run_log, RunOptions};
use cotrate::score_eval::{evaluate, prepare_run, EvalConfig, EvalReport, SourceKind};
use cotrate::{bench, plot};
use cotrate_adapters::csv_runs::read_csv_runs;
use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;

#[derive(Parser)]
#[command(
    name = "cotrate",
    version,
    about = "Self-supervised, online, robot-agnostic traversability estimation"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The paper's score-quality protocol on labelled runs.
    ScoreEval(ScoreEvalArgs),
    /// Replay a log through the realtime executive.
    Run(RunArgs),
    /// The main job on the bundled data.
    Demo(DemoArgs),
    /// Timings printed and written as JSON.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// Backbone patch features of an image or a raw NCHW tensor.
    Features(cotrate_backbone::FeaturesArgs),
    /// Write a simulated world's log as ROS 2 MCAP with ground truth.
    Sim(SimArgs),
    /// Vision evaluation on simulated continual worlds (2-D mIoU, forgetting curves).
    Eval(EvalArgs),
}

#[derive(Args)]
struct EvalArgs {
    /// spot | husky
    #[arg(long)]
    robot: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    out_dir: PathBuf,
    /// Comma-separated: cotrate, no-replay, image-replay, joint.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "cotrate,no-replay,image-replay,joint"
    )]
    methods: Vec<String>,
    /// Backbone ONNX (default: the committed tiny model).
    #[arg(long, default_value = "models/tiny_dinov3.onnx")]
    model: PathBuf,
    /// Length of each simulated log (s).
    #[arg(long, default_value_t = cotrate::eval_vision::DEFAULT_SECONDS)]
    seconds: f64,
}

#[derive(Args)]
struct SimArgs {
    /// spot | husky
    #[arg(long)]
    robot: String,
    /// continual | E1 | E2 | E3
    #[arg(long)]
    scenario: String,
    #[arg(long, default_value_t = 600.0)]
    seconds: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
    /// Camera frame rate, Hz.
    #[arg(long)]
    camera_hz: Option<f64>,
    /// Camera resolution WxH.
    #[arg(long)]
    camera_size: Option<String>,
}

#[derive(Args)]
struct ScoreEvalArgs {
    /// Directory of labelled runs: `<TERRAIN>/<topic>_XX.csv` (exactly one of --csv-dir, --log).
    #[arg(long)]
    csv_dir: Option<PathBuf>,
    /// MCAP log with ground truth (`/gt/terrain_id`, `/gt/effort_table`, e.g. from `cotrate
    /// sim`): runs = its terrain blocks, effort = its effort table.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Continual order of terrains, comma separated (with --log: default the log's visit order).
    #[arg(long, value_delimiter = ',')]
    order: Vec<String>,
    /// Number of terrains (from the start of --order) for base training (with --log: default 3).
    #[arg(long)]
    base: Option<usize>,
    /// Reference terrain A.
    #[arg(long)]
    reference: String,
    #[arg(long, value_enum, default_value = "vae")]
    source: SourceKind,
    /// Bundled profile name or TOML file.
    #[arg(long, default_value = "husky-borealtc")]
    profile: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    json: PathBuf,
    #[arg(long)]
    plot: Option<PathBuf>,
}

#[derive(Args)]
struct RunArgs {
    #[arg(long)]
    profile: String,
    #[arg(long)]
    log: PathBuf,
    /// Resume from this checkpoint.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Write a checkpoint of all learned and executive state at the end.
    #[arg(long)]
    save: Option<PathBuf>,
    #[arg(long)]
    out_json: PathBuf,
    /// Stop after this log time (absolute seconds), e.g. to checkpoint mid-log.
    #[arg(long)]
    until: Option<f64>,
    /// Never wait for the trainer (robot mode); the default is deterministic replay.
    #[arg(long)]
    live: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Score time series as PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Backbone ONNX: with a profile camera, the vision rate group runs.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Write /cotrate/traversability and /cotrate/score to this MCAP file.
    #[arg(long)]
    out_mcap: Option<PathBuf>,
}

#[derive(Args)]
struct DemoArgs {
    /// Where the demo writes its JSON and PNG files.
    #[arg(long, default_value = "demo-out")]
    out_dir: PathBuf,
    /// BorealTC-style data directory (default: the shared dev data).
    #[arg(long)]
    csv_dir: Option<PathBuf>,
}

#[derive(Subcommand)]
enum BenchCmd {
    /// One full score-VAE training step at the profile's batch size.
    VaeStep {
        #[arg(long, default_value = "spot")]
        profile: String,
        #[arg(long)]
        json: PathBuf,
        #[arg(long, default_value_t = 10)]
        runs: usize,
        #[arg(long, default_value_t = 2)]
        warmup: usize,
        /// Threads for the step (PyTorch reference: 2).
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// One backbone inference through tract.
    Backbone(cotrate_backbone::BenchBackboneArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::ScoreEval(a) => score_eval_cmd(&a).map(|_| ()),
        Cmd::Run(a) => run_cmd(&a),
        Cmd::Demo(a) => demo_cmd(&a),
        Cmd::Bench(BenchCmd::VaeStep {
            profile,
            json,
            runs,
            warmup,
            threads,
        }) => bench_vae_cmd(&profile, &json, runs, warmup, threads),
        Cmd::Bench(BenchCmd::Backbone(a)) => cotrate_backbone::run_bench_backbone(&a),
        Cmd::Features(a) => cotrate_backbone::run_features(&a),
        Cmd::Sim(a) => sim_cmd(&a),
        Cmd::Eval(a) => eval_cmd(&a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

fn score_eval_cmd(a: &ScoreEvalArgs) -> Result<EvalReport> {
    let profile = load_profile(&a.profile)?;
    // CSV folders: --order and --base as given, effort measured from the torque channels.
    // A labelled log: runs = its terrain blocks, defaults from its ground truth.
    let (runs, order, base, effort) = match (&a.csv_dir, &a.log) {
        (Some(dir), None) => {
            let Some(base) = a.base else {
                bail!("--base is required with --csv-dir")
            };
            let runs = read_csv_runs(dir, &profile)?;
            if runs.is_empty() {
                bail!("{}: no runs found", dir.display());
            }
            (runs, a.order.clone(), base, None)
        }
        (None, Some(log)) => {
            let l = read_labelled_log(log, &profile)?;
            if l.runs.is_empty() {
                bail!(
                    "{}: no labelled samples of profile `{}`",
                    log.display(),
                    profile.name
                );
            }
            let order = if a.order.is_empty() {
                l.visit_order
            } else {
                a.order.clone()
            };
            (l.runs, order, a.base.unwrap_or(3), Some(l.effort))
        }
        (Some(_), Some(_)) => bail!("give either --csv-dir or --log, not both"),
        (None, None) => {
            bail!("give one of --csv-dir DIR (labelled CSV runs) or --log FILE.mcap (labelled log)")
        }
    };
    let prepared = runs
        .iter()
        .enumerate()
        .map(|(i, r)| prepare_run(&profile, r, i as u32))
        .collect::<Result<Vec<_>, _>>()?;
    let cfg = EvalConfig {
        order,
        base,
        reference: a.reference.clone(),
        source: a.source,
        seed: a.seed,
        effort,
    };
    let pb = bar(1, &format!("{} train", a.source.name()));
    let report = evaluate(&profile, &prepared, &cfg, &mut |done, total| {
        pb.set_length(total);
        pb.set_position(done);
    })?;
    pb.finish_and_clear();
    write_json(&a.json, &report)?;
    if let Some(p) = &a.plot {
        let series: Vec<(String, Vec<f32>)> = report
            .final_scores
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        plot::score_distributions(
            p,
            &format!("{} scores per terrain ({})", a.source.name(), profile.name),
            &series,
        )?;
    }
    Ok(report)
}

fn run_cmd(a: &RunArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let opts = RunOptions {
        exec: ExecutiveConfig {
            mode: if a.live {
                Mode::Live
            } else {
                Mode::Deterministic
            },
            seed: a.seed,
            vision_model: a.model.clone(),
            ..ExecutiveConfig::default()
        },
        checkpoint_in: a.checkpoint.clone(),
        save: a.save.clone(),
        until_s: a.until,
        out_mcap: a.out_mcap.clone(),
        ..RunOptions::default()
    };
    let pb = bar(1000, "replay");
    let report = run_log(&profile, &a.log, &opts, &mut |f| {
        pb.set_position((f * 1000.0) as u64)
    })?;
    pb.finish_and_clear();
    write_json(&a.out_json, &report)?;
    if let Some(p) = &a.plot {
        plot::score_timeline(
            p,
            &format!("{} scores, {}", profile.name, a.log.display()),
            &report.scores,
        )?;
    }
    let c = report.counters;
    println!(
        "messages read {} dropped {} | windows scored {} | train steps {} | adoptions {} | digest {}",
        c.messages_read, c.messages_dropped, c.windows_scored, c.train_steps, c.weight_adoptions, report.digest
    );
    Ok(())
}

fn eval_cmd(a: &EvalArgs) -> Result<()> {
    use cotrate::eval_vision::{evaluate, EvalOptions, Method};
    let opts = EvalOptions {
        robot: a.robot.parse::<cotrate_sim::Robot>()?,
        seed: a.seed,
        out_dir: a.out_dir.clone(),
        methods: a
            .methods
            .iter()
            .map(|m| Method::parse(m))
            .collect::<Result<_, _>>()?,
        model: a.model.clone(),
        seconds: a.seconds,
    };
    let pb = bar(1000, "eval");
    let report = evaluate(&opts, &mut |stage, f| {
        pb.set_message(stage.to_string());
        pb.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    })?;
    pb.finish_and_clear();
    for (name, m) in &report.methods {
        println!(
            "{name:>13}: 2-D mIoU {:.3}, {} steps",
            m.miou_2d, m.train_steps
        );
    }
    println!(
        "{} train frames, {} test frames, {:.1} s",
        report.train_frames, report.test_frames, report.timing["wall_s"]
    );
    Ok(())
}

fn demo_cmd(a: &DemoArgs) -> Result<()> {
    let csv_dir = match &a.csv_dir {
        Some(d) => d.clone(),
        None => default_data_dir().join("borealtc"),
    };
    fs::create_dir_all(&a.out_dir).with_context(|| format!("creating {}", a.out_dir.display()))?;
    println!(
        "COTRATE demo: score-eval protocol on {} (Husky, BorealTC)",
        csv_dir.display()
    );
    let mut rows = Vec::new();
    for source in [
        SourceKind::Vae,
        SourceKind::Vibration,
        SourceKind::Torque,
        SourceKind::Traction,
    ] {
        let args = ScoreEvalArgs {
            csv_dir: Some(csv_dir.clone()),
            log: None,
            order: ["ASPHALT", "FLOORING", "SANDY_LOAM", "SNOW", "ICE"]
                .map(String::from)
                .to_vec(),
            base: Some(3),
            reference: "ASPHALT".into(),
            source,
            profile: "husky-borealtc".into(),
            seed: 0,
            json: a.out_dir.join(format!("score-eval-{}.json", source.name())),
            plot: Some(a.out_dir.join(format!("score-eval-{}.png", source.name()))),
        };
        let r = score_eval_cmd(&args)?;
        rows.push(r);
    }
    println!("\n| source | pearson_effort | pairwise_overlap | average_range | stability |");
    println!("|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            r.source, r.pearson_effort, r.pairwise_overlap, r.average_range, r.stability
        );
    }
    println!("\nJSON and PNG files in {}", a.out_dir.display());
    Ok(())
}

/// `../shared/data` next to the repository (the bundled development data).
fn default_data_dir() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.join("../../shared/data")
}

fn sim_cmd(a: &SimArgs) -> Result<()> {
    use cotrate_sim::{simulate, Robot, Scenario, SimConfig};
    let mut cfg = SimConfig {
        robot: a.robot.parse::<Robot>()?,
        scenario: a.scenario.parse::<Scenario>()?,
        seconds: a.seconds,
        seed: a.seed,
        ..SimConfig::default()
    };
    if let Some(hz) = a.camera_hz {
        cfg.camera_hz = hz;
    }
    if let Some(sz) = &a.camera_size {
        let (w, h) = sz
            .split_once('x')
            .context("--camera-size is WxH, e.g. 320x240")?;
        cfg.camera_size = (
            w.parse().context("camera width")?,
            h.parse().context("camera height")?,
        );
    }
    let pb = bar(1000, "simulate");
    let started = std::time::Instant::now();
    let summary = simulate(&cfg, &a.out, &mut |f| pb.set_position((f * 1000.0) as u64))?;
    pb.finish_and_clear();
    println!(
        "wrote {} ({} messages, {:.1} MB) in {:.1} s; visit order: {}",
        summary.out.display(),
        summary.messages,
        summary.bytes as f64 / 1e6,
        started.elapsed().as_secs_f64(),
        summary.visit_order.join(", ")
    );
    Ok(())
}

fn bench_vae_cmd(
    profile: &str,
    json: &Path,
    runs: usize,
    warmup: usize,
    threads: usize,
) -> Result<()> {
    let profile = load_profile(profile)?;
    let r = bench::vae_step(&profile, warmup, runs, threads, 0)?;
    println!(
        "vae-step {} (W={}, S={}, batch {}): median {:.2} ms, min {:.2} ms over {} runs",
        profile.name,
        profile.w(),
        profile.s(),
        profile.vae.batch,
        r.median_ms,
        r.min_ms,
        r.runs
    );
    write_json(json, &r)
}
