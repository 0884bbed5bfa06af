//! `cotrate`: the command-line program. Subcommands and JSON keys are a contract other tools
//! depend on (see README.md).

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use cotrate::score_eval::{evaluate, prepare_run, EvalConfig, EvalReport, SourceKind};
use cotrate::{bench, bench_map, bench_plan, plot};
use cotrate_adapters::csv_runs::read_csv_runs;
use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;
use cotrate_runtime::executive::{ExecutiveConfig, Mode};
use cotrate_runtime::replay::{run_log, RunOptions};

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
    /// Run on a live ROS 2 graph: subscribe to the profile's topics, publish /cotrate/score.
    #[cfg(feature = "ros2")]
    Live(LiveArgs),
    /// The paper's evaluation on simulated worlds: navigation (E1-E3: effort, EPL, 2.5-D mIoU)
    /// and vision (continual world: 2-D mIoU, forgetting curves).
    Eval(EvalArgs),
    /// The paper's ablation tables: DIR/ablation-TABLE.md (the paper's values beside ours)
    /// and DIR/ablation-TABLE.json.
    Ablate(AblateArgs),
}

#[derive(Args)]
struct AblateArgs {
    /// losses | label-source | masks | components | replay
    #[arg(long)]
    table: String,
    /// spot | husky
    #[arg(long)]
    robot: String,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    out_dir: PathBuf,
    /// Backbone ONNX (default `models/tiny_ssl.onnx`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Length of the continual world (s; default the vision evaluation's; the loss table's
    /// simulated world default 600).
    #[arg(long)]
    seconds: Option<f64>,
    /// Length of the E2 drive (s).
    #[arg(long, default_value_t = 200.0)]
    drive_seconds: f64,
    /// Heads per row (the first drives E2); 2-D keys are their means.
    #[arg(long, default_value_t = 1)]
    head_seeds: usize,
    /// BorealTC runs for the loss table's Husky rows (default ../shared/data/borealtc when
    /// present).
    #[arg(long)]
    borealtc: Option<PathBuf>,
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
    /// Methods, comma separated: euclidean, oracle (navigation only); label-oracle (the
    /// ground truth painted with the training world's per-terrain mean labels: needs a learned
    /// method beside it); cotrate, no-replay, image-replay, i-most, vae-replay, wvn, joint,
    /// wvn-traction, zero-shot (learned: trained on the continual world, then driven through
    /// E1-E3).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "euclidean,oracle,label-oracle,cotrate,no-replay,image-replay,i-most,vae-replay,wvn,joint,wvn-traction,zero-shot"
    )]
    methods: Vec<String>,
    /// Backbone ONNX of the learned methods (default: the committed self-supervised tiny
    /// model, `models/tiny_ssl.onnx`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Length of each simulated log (s; default: 200 for the E drives, the vision default
    /// for the continual worlds).
    #[arg(long)]
    seconds: Option<f64>,
    /// Length of the continual worlds alone (s; overrides `--seconds` for them, the E drives
    /// keep theirs).
    #[arg(long)]
    world_seconds: Option<f64>,
    /// Keep the simulated logs DIR/E1.mcap ...
    #[arg(long)]
    keep_logs: bool,
    /// Robot profile of the navigation methods (a bundled name or a TOML file; default the
    /// robot's simulator profile, `spot-sim` or `husky-sim`).
    #[arg(long)]
    profile: Option<String>,
    /// A `[vision]` override for the vision methods, KEY=VALUE (JSON value), repeatable:
    /// for tuning on seeds that are not reported. A dotted KEY names another section of
    /// their profile (`score.scale=3`), `profile.KEY` a top-level setting
    /// (`profile.vae_channels=[...]`).
    #[arg(long = "vision", value_parser = parse_key_value)]
    vision: Vec<(String, String)>,
    /// A folder of real camera PNGs to run through the trained `cotrate` head
    /// (qualitative; DIR/vision/real_frames.png), e.g. ../shared/data/wvn_images.
    #[arg(long)]
    real_images: Option<PathBuf>,
    /// Only the learned methods' 2-D metrics on the continual worlds (DIR/eval.json as the
    /// vision evaluation writes it), no E1-E3 drives: for tuning.
    #[arg(long)]
    no_drives: bool,
    /// Each learned method is trained from this many differently seeded heads (the first
    /// with `--seed`; its head drives E1-E3); its 2-D keys are the means, `miou_2d_runs`
    /// lists each. One head's 2-D mIoU moves by 2-3 pp with its seed alone.
    #[arg(long, default_value_t = 5)]
    head_seeds: usize,
}

impl EvalArgs {
    /// Length of the continual worlds: `--world-seconds`, else `--seconds`, else the vision
    /// evaluation's default.
    fn continual_seconds(&self) -> f64 {
        self.world_seconds
            .or(self.seconds)
            .unwrap_or(cotrate::eval_vision::DEFAULT_SECONDS)
    }
}

fn parse_key_value(s: &str) -> Result<(String, String), String> {
    s.split_once('=')
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))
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
    /// Camera exposure and white balance: `metered` (auto-exposure on the run's light) or
    /// `fixed` (one exposure for every run's sun and sky).
    #[arg(long, default_value = "metered")]
    exposure: String,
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
    /// Write a checkpoint to this file every `--checkpoint-every` seconds of log time
    /// (atomically: the previous one stays until the new one is complete); resume a killed
    /// run with `--checkpoint FILE` on the same log.
    #[arg(long, requires = "checkpoint_every")]
    checkpoint_path: Option<PathBuf>,
    #[arg(long, requires = "checkpoint_path")]
    checkpoint_every: Option<f64>,
    /// Replay at this many log seconds per wall second (1 = sensor rate) instead of as fast
    /// as possible.
    #[arg(long)]
    pace: Option<f64>,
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
    /// Planning goal X,Y (m, odom); without it the log's /goal_pose, if any.
    #[arg(long, value_parser = parse_xy, allow_hyphen_values = true)]
    goal: Option<[f64; 2]>,
    /// Backbone ONNX: with a profile camera, the vision rate group runs.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Write /cotrate/score, /cotrate/traversability, /cotrate/map, /cotrate/costmap and
    /// /cotrate/path as ROS 2 MCAP.
    #[arg(long)]
    out_mcap: Option<PathBuf>,
    /// PNG of the final 2.5-D map with the last planned path.
    #[arg(long)]
    map_png: Option<PathBuf>,
    /// Slow every trainer (VAE and head) by this many ms per job, on purpose: the
    /// deterministic replay must give the same digest whatever the trainers' speed.
    #[arg(long, default_value_t = 0)]
    slow_trainers_ms: u64,
    /// Perception and map lanes on threads of their own (`threads`) or stepped in turn on
    /// the caller's thread (`single`); both give the same digest in deterministic mode.
    #[arg(long, default_value = "threads")]
    lanes: cotrate_runtime::lane::LaneMode,
}

#[cfg(feature = "ros2")]
#[derive(Args)]
struct LiveArgs {
    #[arg(long)]
    profile: String,
    /// Backbone ONNX: with a profile camera, the vision rate group runs.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Start from this checkpoint (`cotrate run --save`, or a live run's
    /// `--checkpoint-path`).
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Write a checkpoint to this file every `--checkpoint-every` seconds of input time
    /// (atomically, on a lower-priority thread); a restarted `live --checkpoint FILE` goes
    /// on with what was learned.
    #[arg(long, requires = "checkpoint_every")]
    checkpoint_path: Option<PathBuf>,
    #[arg(long, requires = "checkpoint_path")]
    checkpoint_every: Option<f64>,
    /// DDS domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    domain_id: Option<u16>,
    /// Stop after this many seconds (default: run until SIGINT / SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    #[arg(long)]
    out_json: Option<PathBuf>,
    /// Also write the outputs as ROS 2 MCAP (as `run --out-mcap`).
    #[arg(long)]
    out_mcap: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A JSON line of RSS, counters, received samples and per-interval timing every
    /// `--stats-every` wall seconds (what `bench soak` plots).
    #[arg(long)]
    stats_log: Option<PathBuf>,
    #[arg(long, default_value_t = 10.0)]
    stats_every: f64,
    /// SCHED_FIFO priority (1-99) for the executive's thread (overrides `[timing]
    /// executive_fifo`; needs CAP_SYS_NICE or an rtprio limit, else the run says it was
    /// refused).
    #[arg(long)]
    executive_fifo: Option<i32>,
    /// Lock the process's memory at start (`mlockall`; sets `[timing] lock_memory`).
    #[arg(long)]
    lock_memory: bool,
}

#[derive(Args)]
struct DemoArgs {
    /// Where the demo writes its JSON and PNG files.
    #[arg(long, default_value = "demo-out")]
    out_dir: PathBuf,
    /// BorealTC-style data directory (default: the shared dev data).
    #[arg(long)]
    csv_dir: Option<PathBuf>,
    /// Length of the simulated world the pipeline runs on (s).
    #[arg(long, default_value_t = 120.0)]
    seconds: f64,
    /// Length of the continual worlds and E drives of the metrics table (s; default the
    /// Table I protocol's: 160 s continual worlds, 200 s drives).
    #[arg(long)]
    table_seconds: Option<f64>,
    /// Skip the metrics table (Table I protocol on E1-E3).
    #[arg(long)]
    no_table: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Backbone ONNX (default: the committed self-supervised tiny model).
    #[arg(long)]
    model: Option<PathBuf>,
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
    /// Voxel fusion of Ouster-like clouds on one core (points/s), optionally beside Open3D.
    Map(BenchMapArgs),
    /// A* on a SIZE x SIZE grid vs the `pathfinding` crate, and the map + plan cycle.
    Plan(BenchPlanArgs),
    /// A log replayed as fast as possible, trainer busy and idle: per-rate-group timing.
    Cycle(BenchCycleArgs),
    /// `live` for N minutes against the Cyclone DDS peer publishing a simulated Spot (camera,
    /// LiDAR) in a network namespace: RSS, timing, messages sent vs received.
    #[cfg(feature = "ros2")]
    Soak(BenchSoakArgs),
}

#[cfg(feature = "ros2")]
#[derive(Args)]
struct BenchSoakArgs {
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    #[arg(long)]
    json: PathBuf,
    /// RSS and proprio p99 over time (default: the JSON's path with `.png`).
    #[arg(long)]
    png: Option<PathBuf>,
    #[arg(long, default_value = "spot-sim")]
    profile: String,
    /// Backbone ONNX (default: the committed tiny model; `none`: no vision).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The Spot log the peer publishes, looped (default: `cotrate sim --robot spot
    /// --scenario continual --seconds SIM_SECONDS --seed 100` into the work directory).
    #[arg(long)]
    log: Option<PathBuf>,
    #[arg(long, default_value_t = 300.0)]
    sim_seconds: f64,
    /// The Python peer (default: the repository's tests/live/peer.py).
    #[arg(long)]
    peer: Option<PathBuf>,
    /// live's and the peer's files (default: next to the JSON, `<stem>-work`).
    #[arg(long)]
    work_dir: Option<PathBuf>,
    #[arg(long, default_value_t = 10.0)]
    stats_every: f64,
    /// Base training after this many log seconds (reference terrain the first 5/6 of it),
    /// so that every stage, trainers and visual head included, runs before the RSS
    /// baseline at minute 5 (the bundled `spot-sim` starts at 360 s). `0`: the profile's.
    #[arg(long, default_value_t = 60.0)]
    base_train_s: f64,
    /// SCHED_FIFO priority of live's executive thread, as a robot host configures it
    /// (`0`: the normal scheduler).
    #[arg(long, default_value_t = 50)]
    executive_fifo: i32,
    /// Lock live's memory at start (`mlockall`), as a robot host does.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    lock_memory: bool,
}

#[derive(Args)]
struct BenchCycleArgs {
    #[arg(long)]
    profile: String,
    #[arg(long)]
    log: PathBuf,
    /// Backbone ONNX: with a profile camera, the vision group runs.
    #[arg(long)]
    model: Option<PathBuf>,
    #[arg(long)]
    json: PathBuf,
    /// Pin the executive to this CPU (overrides the profile's `[timing] executive_cpu`).
    #[arg(long)]
    executive_cpu: Option<usize>,
    /// Pin the trainer threads to this CPU (overrides `[timing] trainer_cpu`).
    #[arg(long)]
    trainer_cpu: Option<usize>,
    /// SCHED_FIFO priority (1-99) for the executive (overrides `[timing] executive_fifo`;
    /// needs CAP_SYS_NICE or an rtprio limit, else the run says it was refused).
    #[arg(long)]
    executive_fifo: Option<i32>,
    /// Lock the process's memory at start (`mlockall`; sets `[timing] lock_memory`).
    #[arg(long)]
    lock_memory: bool,
    /// Live mode (never wait for a trainer, as on the robot); default: replay semantics, where
    /// the learning and vision groups wait for a late trainer at their adoption cycles.
    #[arg(long)]
    live: bool,
    /// Replay at this many log seconds per wall second (1 = sensor rate, as on the robot)
    /// instead of as fast as possible.
    #[arg(long)]
    pace: Option<f64>,
    /// Only the run with the trainers busy (no idle comparison run).
    #[arg(long)]
    busy_only: bool,
    /// Perception and map lanes on threads of their own (`threads`) or stepped in turn on
    /// the caller's thread (`single`); both give the same digest in deterministic mode.
    #[arg(long, default_value = "threads")]
    lanes: cotrate_runtime::lane::LaneMode,
}

#[derive(Args)]
struct BenchMapArgs {
    #[arg(long)]
    json: PathBuf,
    /// Distinct clouds (0.1 s apart along a drive).
    #[arg(long, default_value_t = 30)]
    clouds: usize,
    /// Times each cloud is fused.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Run this Open3D script (bench/open3d_voxel.py) on the same clouds in the same run.
    #[arg(long)]
    open3d: Option<PathBuf>,
    /// Where the clouds go for the Open3D script (default: next to --json).
    #[arg(long)]
    clouds_out: Option<PathBuf>,
}

#[derive(Args)]
struct BenchPlanArgs {
    #[arg(long, default_value_t = 400)]
    size: usize,
    #[arg(long)]
    json: PathBuf,
    #[arg(long, default_value_t = 20)]
    runs: usize,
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
        Cmd::Bench(BenchCmd::Map(a)) => bench_map_cmd(&a),
        Cmd::Bench(BenchCmd::Plan(a)) => bench_plan_cmd(&a),
        Cmd::Bench(BenchCmd::Cycle(a)) => bench_cycle_cmd(&a),
        #[cfg(feature = "ros2")]
        Cmd::Bench(BenchCmd::Soak(a)) => bench_soak_cmd(&a),
        Cmd::Features(a) => cotrate_backbone::run_features(&a),
        Cmd::Sim(a) => sim_cmd(&a),
        Cmd::Eval(a) => eval_cmd(&a),
        Cmd::Ablate(a) => ablate_cmd(&a),
        #[cfg(feature = "ros2")]
        Cmd::Live(a) => live_cmd(&a),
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

/// A bar for a `progress(stage, fraction)` callback: the stage as message, the fraction as
/// position.
fn stage_bar(what: &str) -> (ProgressBar, impl FnMut(&str, f64)) {
    let pb = bar(1000, what);
    let shown = pb.clone();
    (pb, move |stage: &str, f: f64| {
        shown.set_message(stage.to_string());
        shown.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    })
}

/// `eval`'s run with a progress bar; prints the `table.md` it wrote.
fn eval_with_bar(
    opts: &cotrate::eval::all::AllOptions,
    profile: &cotrate_core::profile::Profile,
) -> Result<cotrate::eval::EvalReport> {
    let (pb, mut progress) = stage_bar("eval");
    let report = cotrate::eval::all::run_all(opts, profile, &mut progress)?;
    pb.finish_and_clear();
    print!("{}", fs::read_to_string(opts.out_dir.join("table.md"))?);
    Ok(report)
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

/// `X,Y` (two finite numbers) as a point.
fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("`{s}`: expected X,Y (two numbers, e.g. 3.2,4.1)");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let num = |v: &str| v.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    Ok([num(x).ok_or_else(bad)?, num(y).ok_or_else(bad)?])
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
            trainer: cotrate_runtime::trainer::TrainerOptions {
                artificial_delay: std::time::Duration::from_millis(a.slow_trainers_ms),
                ..Default::default()
            },
            lanes: a.lanes,
            ..ExecutiveConfig::default()
        },
        checkpoint_in: a.checkpoint.clone(),
        save: a.save.clone(),
        until_s: a.until,
        goal: a.goal,
        out_mcap: a.out_mcap.clone(),
        keep_map: a.map_png.is_some(),
        pace: a.pace,
        checkpoint_every: a.checkpoint_path.clone().zip(a.checkpoint_every),
        ..RunOptions::default()
    };
    let pb = bar(1000, "replay");
    let report = run_log(&profile, &a.log, &opts, &mut |f| {
        pb.set_position((f * 1000.0) as u64)
    })?;
    pb.finish_and_clear();
    if let Some(png) = &a.map_png {
        cotrate::map_png::write_final_map(png, &profile.name, &a.log, &report)?;
    }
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
    print!("{}", cotrate_runtime::timing::table(&report.timing));
    print!("{}", cotrate_runtime::lane::table(&report.lanes));
    if let Some(m) = report.map {
        println!(
            "map: clouds fused {} (bad layout {}, no pose {}, queue full {}) | points {} | 2.5-D updates {} | plans {} (goal outside map {}, unreachable {}) | last plan {:?}",
            m.clouds_fused, m.clouds_bad_layout, m.clouds_no_pose, m.clouds_queue_full,
            m.points_fused, m.map_updates, m.plans, m.plans_goal_outside_map, m.plans_unreachable,
            report.plan
        );
    }
    Ok(())
}

#[cfg(feature = "ros2")]
fn live_cmd(a: &LiveArgs) -> Result<()> {
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    let mut profile = load_profile(&a.profile)?;
    if a.executive_fifo.is_some() {
        profile.timing.executive_fifo = a.executive_fifo;
    }
    profile.timing.lock_memory |= a.lock_memory;
    let domain_id = match a.domain_id {
        Some(d) => d,
        None => match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => v
                .trim()
                .parse()
                .with_context(|| format!("ROS_DOMAIN_ID `{v}` is not a domain id"))?,
            _ => 0,
        },
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context("installing signal handler")?;
    }
    let opts = cotrate::live::LiveOptions {
        exec: ExecutiveConfig {
            mode: Mode::Live,
            seed: a.seed,
            vision_model: a.model.clone(),
            ..ExecutiveConfig::default()
        },
        checkpoint_in: a.checkpoint.clone(),
        domain_id,
        duration_s: a.duration,
        out_mcap: a.out_mcap.clone(),
        stats_log: a.stats_log.clone(),
        stats_every_s: a.stats_every,
        checkpoint_every: a.checkpoint_path.clone().zip(a.checkpoint_every),
    };
    eprintln!(
        "cotrate live: profile {} on DDS domain {domain_id}",
        profile.name
    );
    let report = cotrate::live::run_live(&profile, &opts, &stop)?;
    if let Some(p) = &a.out_json {
        write_json(p, &report)?;
    }
    let c = report.run.counters;
    println!(
        "received {:?} | published {:?} | messages read {} dropped {} | windows scored {} | adoptions {}",
        report.received, report.published, c.messages_read, c.messages_dropped, c.windows_scored, c.weight_adoptions
    );
    Ok(())
}

#[cfg(feature = "ros2")]
fn bench_soak_cmd(a: &BenchSoakArgs) -> Result<()> {
    use cotrate::bench_soak::{run_soak, unavailable, SoakOptions};
    if let Some(why) = unavailable() {
        bail!("bench soak cannot run here: {why}");
    }
    let work_dir = a.work_dir.clone().unwrap_or_else(|| {
        let stem = a.json.file_stem().unwrap_or_default().to_string_lossy();
        a.json.with_file_name(format!("{stem}-work"))
    });
    fs::create_dir_all(&work_dir).with_context(|| format!("creating {}", work_dir.display()))?;
    let log = match &a.log {
        Some(l) => l.clone(),
        None => {
            let out = work_dir.join(format!("spot-soak-{:.0}s.mcap", a.sim_seconds));
            if !out.exists() {
                sim_cmd(&SimArgs {
                    robot: "spot".into(),
                    scenario: "continual".into(),
                    seconds: a.sim_seconds,
                    seed: 100,
                    out: out.clone(),
                    camera_hz: None,
                    camera_size: None,
                    exposure: "metered".into(),
                })?;
            }
            out
        }
    };
    let model = match &a.model {
        Some(m) if m.as_os_str() == "none" => None,
        Some(m) => Some(m.clone()),
        None => Some(default_model()),
    };
    let profile = if a.base_train_s > 0.0 {
        let text = match cotrate_adapters::profile::bundled_profile_text(&a.profile) {
            Some(t) => t.to_string(),
            None => fs::read_to_string(&a.profile)
                .with_context(|| format!("reading profile {}", a.profile))?,
        };
        let s = load_profile(&a.profile)?.schedule;
        let text = text
            .replace(
                &format!("base_train_s = {:?}", s.base_train_s),
                &format!("base_train_s = {:?}", a.base_train_s),
            )
            .replace(
                &format!("reference_end_s = {:?}", s.reference_end_s),
                &format!(
                    "reference_end_s = {:?}",
                    s.reference_start_s + (a.base_train_s - s.reference_start_s) * 5.0 / 6.0
                ),
            );
        let path = work_dir.join("soak-profile.toml");
        fs::write(&path, &text)?;
        let p = load_profile(&path.to_string_lossy())?;
        if (p.schedule.base_train_s - a.base_train_s).abs() > 1e-9 {
            bail!(
                "--base-train-s: could not rewrite the `[schedule]` of {}",
                a.profile
            );
        }
        path.to_string_lossy().into_owned()
    } else {
        a.profile.clone()
    };
    let abs = |p: PathBuf| fs::canonicalize(&p).unwrap_or(p);
    let opts = SoakOptions {
        minutes: a.minutes,
        cotrate: std::env::current_exe().context("the cotrate binary")?,
        profile,
        model: model.map(abs),
        log: abs(log),
        peer: abs(a.peer.clone().unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/live/peer.py")
        })),
        work_dir: abs(work_dir),
        stats_every_s: a.stats_every,
        executive_fifo: (a.executive_fifo > 0).then_some(a.executive_fifo),
        lock_memory: a.lock_memory,
    };
    let png = a
        .png
        .clone()
        .unwrap_or_else(|| a.json.with_extension("png"));
    println!(
        "soak: {:.1} min of `cotrate live --profile {}` against the Cyclone DDS peer publishing {} (files in {})",
        a.minutes,
        a.profile,
        opts.log.display(),
        opts.work_dir.display()
    );
    let r = run_soak(&opts, &a.json, &png)?;
    println!(
        "RSS {:.1} MB at minute {:.1} -> {:.1} MB at the end ({:+.2} %, max {:+.2} %) | sent {} lost {} | proprio overruns {} (p99 per interval up to {:.0} us) | {:?}",
        r.rss_mb_baseline, r.rss_baseline_minute, r.rss_mb_end, r.rss_growth_pct, r.rss_growth_max_pct,
        r.messages_sent, r.messages_lost, r.proprio_overruns, r.proprio_p99_us_max_interval, r.must_show
    );
    Ok(())
}

fn demo_cmd(a: &DemoArgs) -> Result<()> {
    let started = std::time::Instant::now();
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
    let model = a.model.clone().unwrap_or_else(default_model);

    println!(
        "\nThe pipeline: scores -> camera -> map -> path on a {:.0} s simulated Spot world",
        a.seconds
    );
    let opts = cotrate::demo::DemoOptions {
        out_dir: a.out_dir.join("pipeline"),
        model: model.clone(),
        seconds: a.seconds,
        seed: a.seed,
    };
    let (pb, mut progress) = stage_bar("pipeline");
    let p = cotrate::demo::pipeline(&opts, &mut progress)?;
    pb.finish_and_clear();
    let c = &p.run.counters;
    println!(
        "windows scored {} | VAE steps {} | camera frames {} | footprint labels {} | head steps {} \
         (adopted {}) | digest {}",
        c.windows_scored,
        c.train_steps,
        c.frames_read,
        c.footprint_labels,
        c.head_train_steps,
        c.head_adoptions,
        p.run.digest
    );
    if let (Some(m), Some(plan)) = (&p.run.map, &p.run.plan) {
        println!(
            "map: {} clouds, {} points | plan back to ({:.1}, {:.1}) m in odom: {plan:?}",
            m.clouds_fused, m.points_fused, p.goal[0], p.goal[1]
        );
    }
    println!(
        "{} messages on {} topics in {} (simulate {:.0} s, run {:.0} s, merge {:.0} s)",
        p.topics.values().sum::<u64>(),
        p.topics.len(),
        p.mcap.display(),
        p.simulate_s,
        p.run_s,
        p.merge_s
    );
    let mut files: Vec<PathBuf> = p.files.clone();

    if !a.no_table {
        use cotrate::eval::all::AllOptions;
        let robot = cotrate_sim::Robot::Spot;
        let dir = a.out_dir.join("table");
        let world_seconds = a
            .table_seconds
            .unwrap_or(cotrate::eval_vision::DEFAULT_SECONDS);
        let drive_seconds = a.table_seconds.unwrap_or(cotrate::eval::DRIVE_SECONDS);
        println!(
            "\nThe metrics (Table I protocol): {world_seconds:.0} s continual worlds, {drive_seconds:.0} s drives of E1-E3"
        );
        let profile = load_profile(cotrate::eval::robot_profile(robot))?;
        let opts = AllOptions {
            robot,
            seed: a.seed,
            out_dir: dir.clone(),
            methods: [
                "euclidean",
                "oracle",
                "cotrate",
                "no-replay",
                "image-replay",
            ]
            .map(String::from)
            .to_vec(),
            model,
            drive_seconds,
            world_seconds,
            keep_logs: false,
            vision: Vec::new(),
            real_images: None,
            head_seeds: 1,
            variants: Vec::new(),
            envs: cotrate::eval::ENVS.to_vec(),
        };
        let report = eval_with_bar(&opts, &profile)?;
        println!("({:.0} s)", report.timing.wall_s);
        for f in fs::read_dir(&dir)? {
            let f = f?.path();
            if f.extension()
                .is_some_and(|e| e == "png" || e == "json" || e == "md")
            {
                files.push(f);
            }
        }
    }
    for r in &rows {
        for ext in ["json", "png"] {
            files.push(a.out_dir.join(format!("score-eval-{}.{ext}", r.source)));
        }
    }
    files.sort();
    println!(
        "\nFiles written ({:.0} s in all):",
        started.elapsed().as_secs_f64()
    );
    for f in &files {
        let size = fs::metadata(f).map(|m| m.len()).unwrap_or(0);
        println!("  {:>10}  {}", size, f.display());
    }
    Ok(())
}

/// The committed self-supervised tiny backbone (`models/pretrain_backbone.py`; BENCHMARKS
/// "Self-supervised tiny backbone"): `models/tiny_ssl.onnx` from the working directory, or
/// next to this crate.
fn default_model() -> PathBuf {
    let here = PathBuf::from("models/tiny_ssl.onnx");
    if here.exists() {
        return here;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/tiny_ssl.onnx")
}

/// `../shared/data` next to the repository (the bundled development data).
fn default_data_dir() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.join("../../../shared/data")
}

fn sim_cmd(a: &SimArgs) -> Result<()> {
    use cotrate_sim::{simulate, Robot, Scenario, SimConfig};
    let mut cfg = SimConfig {
        robot: a.robot.parse::<Robot>()?,
        scenario: a.scenario.parse::<Scenario>()?,
        seconds: a.seconds,
        seed: a.seed,
        exposure: a.exposure.parse()?,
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

fn bench_map_cmd(a: &BenchMapArgs) -> Result<()> {
    let pb = bar(1, "fuse");
    let (mut r, clouds) = bench_map::bench_map(a.clouds, a.rounds, &mut |done, total| {
        pb.set_length(total);
        pb.set_position(done);
    })?;
    pb.finish_and_clear();
    println!(
        "bench map: {:.2} M points/s on one core ({} clouds of {:.0} points, median {:.2} ms per cloud, {:.0} % with traversability)",
        r.points_per_s / 1e6,
        r.clouds,
        r.points_per_cloud,
        r.median_ms_per_cloud,
        100.0 * r.with_traversability
    );
    if let Some(script) = &a.open3d {
        let path = a
            .clouds_out
            .clone()
            .unwrap_or_else(|| a.json.with_extension("clouds.bin"));
        bench_map::write_clouds(&path, &clouds)?;
        let o3d_json = a.json.with_extension("open3d.json");
        let status = std::process::Command::new("python3")
            .arg(script)
            .args(["--clouds", &path.to_string_lossy()])
            .args(["--voxel", &r.voxel_m.to_string()])
            .args(["--json", &o3d_json.to_string_lossy()])
            .status()
            .with_context(|| format!("running python3 {}", script.display()))?;
        if !status.success() {
            bail!("{} failed ({status})", script.display());
        }
        let o3d: serde_json::Value = serde_json::from_str(
            &fs::read_to_string(&o3d_json)
                .with_context(|| format!("reading {}", o3d_json.display()))?,
        )?;
        let pps = o3d["points_per_s"]
            .as_f64()
            .context("open3d JSON has no points_per_s")?;
        r.open3d_points_per_s = Some(pps);
        r.open3d_version = o3d["version"].as_str().map(String::from);
        r.ratio_vs_open3d = Some(r.points_per_s / pps);
        println!(
            "open3d voxel_down_sample: {:.2} M points/s; ratio {:.2}",
            pps / 1e6,
            r.points_per_s / pps
        );
    }
    write_json(&a.json, &r)
}

fn bench_cycle_cmd(a: &BenchCycleArgs) -> Result<()> {
    let mut profile = load_profile(&a.profile)?;
    if a.executive_cpu.is_some() {
        profile.timing.executive_cpu = a.executive_cpu;
    }
    if a.trainer_cpu.is_some() {
        profile.timing.trainer_cpu = a.trainer_cpu;
    }
    if a.executive_fifo.is_some() {
        profile.timing.executive_fifo = a.executive_fifo;
    }
    profile.timing.lock_memory |= a.lock_memory;
    profile.validate()?;
    let exec = ExecutiveConfig {
        vision_model: a.model.clone(),
        mode: if a.live {
            Mode::Live
        } else {
            Mode::Deterministic
        },
        lanes: a.lanes,
        ..ExecutiveConfig::default()
    };
    let pb = bar(2000, "replay busy, then idle");
    let r = cotrate::bench_cycle::bench_cycle(
        &profile,
        &a.log,
        &exec,
        a.pace,
        a.busy_only,
        &mut |run, f| pb.set_position(run as u64 * 1000 + (f * 1000.0) as u64),
    )?;
    pb.finish_and_clear();
    for note in &r.thread_policy {
        println!("thread policy: {note}");
    }
    let runs = [("busy", Some(&r.busy)), ("idle", r.idle.as_ref())];
    for (name, run) in runs.into_iter().filter_map(|(n, r)| Some((n, r?))) {
        println!(
            "trainer {name}: {:.1} log s in {:.1} s wall (realtime factor {:.1}), train steps {}, head steps {}, waited for trainers {} times, {:.0} ms (max {:.0} ms)",
            run.log_s, run.wall_s, run.realtime_factor, run.train_steps, run.head_train_steps,
            run.trainer_wait.waits, run.trainer_wait.total_ms, run.trainer_wait.max_ms
        );
        print!("{}", cotrate_runtime::timing::table(&run.timing));
        print!("{}", cotrate_runtime::lane::table(&run.lanes));
    }
    write_json(&a.json, &r)
}

fn bench_plan_cmd(a: &BenchPlanArgs) -> Result<()> {
    let pb = bar(1, "plan");
    let r = bench_plan::bench_plan(a.size, a.runs, &mut |done, total| {
        pb.set_length(total);
        pb.set_position(done);
    })?;
    pb.finish_and_clear();
    println!(
        "bench plan {0}x{0}: ours {1:.2} ms, pathfinding {2:.2} ms (median of {3}; equal cost {4:.4}); map + plan cycle {5:.2} ms (fuse {6:.2}, 2.5-D {7:.2}, plan {8:.2})",
        r.size,
        r.median_ms,
        r.pathfinding_median_ms,
        r.runs,
        r.check.cost,
        r.cycle_median_ms,
        r.cycle_insert_median_ms,
        r.cycle_elevation_median_ms,
        r.cycle_plan_median_ms
    );
    write_json(&a.json, &r)
}

/// `cotrate eval --no-drives`: the learned methods' 2-D metrics only
/// ([`cotrate::eval_vision::evaluate`]).
fn eval_vision_only(a: &EvalArgs, robot: cotrate_sim::Robot) -> Result<()> {
    use cotrate::eval_vision::{evaluate, EvalOptions};
    let opts = EvalOptions {
        robot,
        seed: a.seed,
        out_dir: a.out_dir.clone(),
        methods: cotrate::eval::all::learned_methods(&a.methods)?,
        model: a.model.clone().unwrap_or_else(default_model),
        seconds: a.continual_seconds(),
        vision: a.vision.clone(),
        keep_logs: a.keep_logs,
        real_images: a.real_images.clone(),
        head_seeds: a.head_seeds,
        variants: Vec::new(),
    };
    let (pb, mut progress) = stage_bar("eval (no drives)");
    let v = evaluate(&opts, &mut progress)?;
    pb.finish_and_clear();
    for (name, m) in &v.report.methods {
        let f = &m.fidelity;
        println!(
            "{name:<14} 2-D mIoU {:.3}  label band {:.3}  spearman pred-label {:.2}  \
             pred-truth {:.2}  MAE pred-label {:.3}",
            m.miou_2d,
            f.miou_2d_label_band,
            f.spearman_pred_label,
            f.spearman_pred_truth,
            f.mae_pred_label
        );
    }
    println!("eval.json, forgetting.png in {}", a.out_dir.display());
    Ok(())
}

/// `cotrate ablate`: one of the paper's ablation tables ([`cotrate::ablate`]), printed.
fn ablate_cmd(a: &AblateArgs) -> Result<()> {
    use cotrate::ablate::{self, losses, AblateOptions, Table};
    let table = Table::parse(&a.table)?;
    let robot = a.robot.parse::<cotrate_sim::Robot>()?;
    let default_seconds = match table {
        Table::Losses => 600.0,
        _ => cotrate::eval_vision::DEFAULT_SECONDS,
    };
    let opts = AblateOptions {
        table,
        robot,
        seed: a.seed,
        out_dir: a.out_dir.clone(),
        model: a.model.clone().unwrap_or_else(default_model),
        world_seconds: a.seconds.unwrap_or(default_seconds),
        drive_seconds: a.drive_seconds,
        head_seeds: a.head_seeds,
        borealtc: a.borealtc.clone().or_else(losses::default_borealtc),
    };
    fs::create_dir_all(&a.out_dir)?;
    let (pb, mut progress) = stage_bar(&format!("ablate {}", table.name()));
    if table == Table::Losses {
        losses::run_losses(&opts, &mut progress)?;
    } else {
        let profile = load_profile(cotrate::eval::robot_profile(robot))?;
        ablate::run_nav_table(&opts, &profile, &mut progress)?;
    }
    pb.finish_and_clear();
    let md = a.out_dir.join(format!("ablation-{}.md", table.name()));
    print!("{}", fs::read_to_string(&md)?);
    Ok(())
}

/// `cotrate eval`: every method's Table I keys into DIR/eval.json, DIR/table.md and the
/// pictures ([`cotrate::eval::all`]); the table is printed.
fn eval_cmd(a: &EvalArgs) -> Result<()> {
    use cotrate::eval::all::AllOptions;
    use cotrate::eval::robot_profile;
    let robot = a.robot.parse::<cotrate_sim::Robot>()?;
    if a.no_drives {
        return eval_vision_only(a, robot);
    }
    let profile = load_profile(a.profile.as_deref().unwrap_or(robot_profile(robot)))?;
    let opts = AllOptions {
        robot,
        seed: a.seed,
        out_dir: a.out_dir.clone(),
        methods: a.methods.clone(),
        model: a.model.clone().unwrap_or_else(default_model),
        drive_seconds: a.seconds.unwrap_or(cotrate::eval::DRIVE_SECONDS),
        world_seconds: a.continual_seconds(),
        keep_logs: a.keep_logs,
        vision: a.vision.clone(),
        real_images: a.real_images.clone(),
        head_seeds: a.head_seeds,
        variants: Vec::new(),
        envs: cotrate::eval::ENVS.to_vec(),
    };
    let report = eval_with_bar(&opts, &profile)?;
    println!(
        "eval.json, table.md, E1.png, E2.png, E3.png in {} ({:.0} s)",
        a.out_dir.display(),
        report.timing.wall_s
    );
    Ok(())
}

#[cfg(test)]
mod readme_commands;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_parses_as_written_in_the_help() {
        assert_eq!(parse_xy("3.2,4.1"), Ok([3.2, 4.1]));
        assert_eq!(parse_xy("-3, 4"), Ok([-3.0, 4.0]));
        for bad in ["3.2", "3.2,", "a,1", "1,NaN", "1,inf"] {
            assert!(parse_xy(bad).is_err(), "{bad}");
        }
        let cli = Cli::try_parse_from([
            "cotrate",
            "run",
            "--profile",
            "jackal",
            "--log",
            "x.mcap",
            "--out-json",
            "o.json",
            "--goal",
            "-3.2,4.1",
        ]);
        assert!(cli.is_ok(), "{:?}", cli.err());
    }
}
