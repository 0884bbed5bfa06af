//! The whole of `cotrate eval` (paper, "Experimental Settings", Table I): the learned
//! methods' heads are trained on the continual world first ([`crate::eval_vision`]: 2-D
//! mIoU, forgetting, in `DIR/vision/`), then every method, geometry, oracle and learned
//! alike, drives E1-E3 ([`super::run_eval`]: the learned heads through
//! [`super::learned::LearnedSource`], backbone features shared per drive). One `eval.json`
//! with every method's keys, `table.md` ([`super::table`]), `E1.png`..`E3.png` with every
//! method's paths, `forgetting.png`, `ratings.png`, `overlays.png` (test frames, every
//! learned method's traversability side by side; columns in `overlays.txt`).

use std::path::PathBuf;
use std::time::Instant;

use cotrate_core::profile::Profile;
use cotrate_sim::Robot;

use super::learned::FeatureCache;
use super::{run_eval, table, write_report, EvalConfig, EvalReport, LearnedHeads, METHODS};
use crate::eval_vision::{self, EvalOptions, Method, Variant};
use cotrate_runtime::vision_group::load_backbone;
use cotrate_runtime::RuntimeError;
use cotrate_sim::Scenario;

/// Every method, in the default order.
pub const ALL_METHODS: [&str; 12] = [
    "euclidean",
    "oracle",
    "label-oracle",
    "cotrate",
    "no-replay",
    "image-replay",
    "i-most",
    "vae-replay",
    "wvn",
    "joint",
    "wvn-traction",
    "zero-shot",
];

/// What `cotrate eval` was asked.
#[derive(Debug, Clone)]
pub struct AllOptions {
    pub robot: Robot,
    pub seed: u64,
    pub out_dir: PathBuf,
    pub methods: Vec<String>,
    /// Backbone of the learned methods.
    pub model: PathBuf,
    /// Length of each E drive (s).
    pub drive_seconds: f64,
    /// Length of the continual worlds (s).
    pub world_seconds: f64,
    pub keep_logs: bool,
    /// `[vision]` overrides of the learned methods (tuning).
    pub vision: Vec<(String, String)>,
    pub real_images: Option<PathBuf>,
    /// Head seeds per learned method ([`EvalOptions::head_seeds`]).
    pub head_seeds: usize,
    /// Learned rows beyond the methods (the ablations' variants), trained and driven
    /// under their own names.
    pub variants: Vec<Variant>,
    /// The environments driven ([`super::ENVS`] unless narrowed).
    pub envs: Vec<Scenario>,
}

/// The learned methods among `names` (every name but the navigation-only ones).
pub fn learned_methods(names: &[String]) -> Result<Vec<Method>, RuntimeError> {
    names
        .iter()
        .filter(|m| !METHODS.contains(&m.as_str()))
        .map(|m| Method::parse(m))
        .collect()
}

/// Runs the evaluation (see the module docs); `progress(stage, fraction)`.
pub fn run_all(
    opts: &AllOptions,
    profile: &Profile,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<EvalReport, RuntimeError> {
    let start = Instant::now();
    let learned = learned_methods(&opts.methods)?;
    let io = |path: PathBuf| move |source| RuntimeError::Io { path, source };
    std::fs::create_dir_all(&opts.out_dir).map_err(io(opts.out_dir.clone()))?;
    let vdir = opts.out_dir.join("vision");
    let vision = if learned.is_empty() && opts.variants.is_empty() {
        None
    } else {
        let vopts = EvalOptions {
            robot: opts.robot,
            seed: opts.seed,
            out_dir: vdir.clone(),
            methods: learned,
            model: opts.model.clone(),
            seconds: opts.world_seconds,
            vision: opts.vision.clone(),
            keep_logs: opts.keep_logs,
            real_images: opts.real_images.clone(),
            head_seeds: opts.head_seeds,
            variants: opts.variants.clone(),
        };
        let v = eval_vision::evaluate(&vopts, &mut |s, f| progress(s, f))?;
        let label_means = v
            .report
            .labels_per_increment
            .iter()
            .map(|(t, l)| (t.clone(), l.mean_t_v))
            .collect();
        let mut backbone_profile = profile.clone();
        eval_vision::override_profile(&mut backbone_profile, &opts.vision)?;
        let cache = FeatureCache::new(load_backbone(&backbone_profile, &opts.model)?);
        Some((
            v.report,
            LearnedHeads {
                cache,
                heads: v.heads,
                label_means,
            },
        ))
    };
    let vision_s = start.elapsed().as_secs_f64();
    let cfg = EvalConfig {
        robot: opts.robot,
        seed: opts.seed,
        out_dir: opts.out_dir.clone(),
        methods: opts
            .methods
            .iter()
            .cloned()
            .chain(opts.variants.iter().map(|v| v.name.clone()))
            .collect(),
        model: vision.as_ref().map(|_| opts.model.clone()),
        seconds: opts.drive_seconds,
        keep_logs: opts.keep_logs,
        envs: opts.envs.clone(),
    };
    let (vreport, mut heads) = match vision {
        Some((r, h)) => (Some(r), Some(h)),
        None => (None, None),
    };
    let mut report = run_eval(&cfg, profile, heads.as_mut(), &mut |done, total, what| {
        progress(what, done as f64 / total.max(1) as f64)
    })?;
    if let Some(v) = vreport {
        for (name, m) in v.methods {
            if let Some(r) = report.methods.get_mut(&name) {
                r.vision = Some(m);
            }
        }
        for name in [
            "forgetting.png",
            "ratings.png",
            "overlays.png",
            "overlays.txt",
        ] {
            let (from, to) = (vdir.join(name), opts.out_dir.join(name));
            if from.exists() {
                std::fs::copy(&from, &to).map_err(io(to))?;
            }
        }
    }
    report.timing.vision_s = vision_s;
    report.timing.wall_s = start.elapsed().as_secs_f64();
    write_report(&opts.out_dir, &report)?;
    let md = opts.out_dir.join("table.md");
    std::fs::write(&md, table::table_md(&report)).map_err(io(md))?;
    Ok(report)
}
