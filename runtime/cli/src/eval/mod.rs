//! `cotrate eval` (paper, "Experimental Settings" and Table I): for each test environment
//! E1, E2, E3 of a seed the simulator writes the robot's drive along its start/goal pairs as
//! an ordinary ROS 2 log; per method the log is replayed through the LiDAR and planning rate
//! groups ([`cotrate_runtime::map_group::MapGroup`]: every point takes the method's traversability of
//! the camera frame closest in time), and every start/goal pair of `/gt/goals` is planned on
//! the resulting 2.5-D map. Per method and environment: `effort`, `epl`, `miou_25d` and the
//! `paths` ([`metrics`], against [`truth`]); pictures of each environment with every
//! method's paths ([`plot`]).
//!
//! Methods here: `euclidean` (the map from geometry only, A* with `w_trav = 0`) and `oracle`
//! ([`oracle::Oracle`]: traversability from the ground-truth label images and the effort
//! table, the upper bound). Learned methods come as trained heads ([`LearnedHeads`],
//! [`learned::LearnedSource`]); their 2-D keys (`miou_2d`, `iou_2d`, `forgetting`, from
//! [`crate::eval_vision`]) sit beside `envs`, absent for the methods without a visual model.
//!
//! The map of an evaluation is anchored on the environment (extent [`EVAL_EXTENT_M`]) so
//! every start and goal lies on it; unknown cells follow the profile's `[plan] unknown`
//! policy (default: free at geometry-only cost, `T` the mean of the known cells).

pub mod all;
pub mod learned;
pub mod metrics;
pub mod nav;
pub mod oracle;
pub mod paper;
pub mod plot;
pub mod table;
pub mod truth;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use cotrate_core::map::TravImage;
use cotrate_core::plan::PlanConfig;
use cotrate_core::profile::Profile;
use cotrate_core::vision::predictor::Predictor;
use cotrate_core::CoreError;
use cotrate_sim::{Robot, Scenario, SimConfig};

use cotrate_runtime::RuntimeError;

/// Side of the evaluation map (m): the 50 m test environments with their walls and a margin.
pub const EVAL_EXTENT_M: f64 = 64.0;

/// An owned traversability image a [`TravSource`] writes (allocated once; the size may
/// change up to its capacity, e.g. a patch-level prediction smaller than the camera).
#[derive(Debug, Clone)]
pub struct PredictionBuffer {
    data: Vec<f32>,
    width: usize,
    height: usize,
}

impl PredictionBuffer {
    /// Room for `pixels` values.
    pub fn with_capacity(pixels: usize) -> Self {
        PredictionBuffer {
            data: Vec::with_capacity(pixels),
            width: 0,
            height: 0,
        }
    }

    /// Sizes the image `width x height` (NaN-filled) and returns its row-major values.
    pub fn reset(&mut self, width: usize, height: usize) -> Result<&mut [f32], CoreError> {
        let n = width * height;
        if n == 0 || n > self.data.capacity() {
            return Err(CoreError::Shape {
                what: "prediction image pixels (0 < n <= capacity)",
                expected: self.data.capacity(),
                got: n,
            });
        }
        self.data.clear();
        self.data.resize(n, f32::NAN);
        self.width = width;
        self.height = height;
        Ok(&mut self.data)
    }

    /// The image as the map reads it.
    pub fn image(&self) -> Result<TravImage<'_>, CoreError> {
        TravImage::new(&self.data, self.width, self.height)
    }
}

/// A method's traversability for the navigation drives (the camera prediction the LiDAR
/// points take).
pub trait TravSource {
    /// Traversability for one camera frame of an E log: `rgb` is rgb8 (`width x height`),
    /// `label` the `/gt/terrain_label` image (mono8, terrain id per pixel) of the same stamp
    /// when present. Writes `out` (values in [0, 1], NaN = not predicted; any size up to its
    /// capacity, the camera's pixels: the map scales pixel coordinates per axis). Returns
    /// `Ok(false)` when it predicts nothing for this frame.
    fn predict(
        &mut self,
        stamp: f64,
        rgb: &[u8],
        width: usize,
        height: usize,
        label: Option<&[u8]>,
        out: &mut PredictionBuffer,
    ) -> Result<bool, RuntimeError>;
}

/// One planned start/goal pair (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct PathResult {
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub length_m: f64,
    /// `U = sum u_i ds_i` along the path.
    pub effort: f64,
    /// The planner found a path to the goal's cell.
    pub reached: bool,
    /// Length over ground-truth obstacle cells (rocks the map let through).
    pub obstacle_m: f64,
}

/// One method in one environment (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct EnvResult {
    /// Mean `U` over the environment's paths.
    pub effort: f64,
    /// Total `U` over total length of the environment's paths.
    pub epl: f64,
    /// 2.5-D map traversability vs the terrain grid (+-2 std rule); null without a
    /// traversability layer (`euclidean`).
    pub miou_25d: Option<f64>,
    pub paths: Vec<PathResult>,
    /// 2-D segmentation mIoU of the method's camera predictions (learned methods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub miou_2d: Option<f64>,
    /// 2-D IoU per terrain (learned methods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iou_2d: Option<BTreeMap<String, f64>>,
    /// Map and replay counters of the drive.
    pub map: cotrate_runtime::map_group::MapCounters,
    /// The share of the oracle's saving over euclidean the method gets:
    /// `(euclidean effort - effort) / (euclidean effort - oracle effort)` (1 = the oracle's
    /// saving, 0 = none, negative = costlier than euclidean); null without both references
    /// in the run or when the oracle saves nothing.
    pub capture: Option<f64>,
}

/// One method over the environments (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// `E1`, `E2`, `E3`.
    pub envs: BTreeMap<String, EnvResult>,
    /// A learned method's 2-D keys (`miou_2d`, `iou_2d`, `forgetting`, ...), flattened
    /// beside `envs`.
    #[serde(flatten)]
    pub vision: Option<crate::eval_vision::MethodResult>,
}

/// The learned methods' trained heads (by method name) and the backbone their features
/// come from, shared by all of them.
pub struct LearnedHeads {
    pub cache: learned::FeatureCache,
    pub heads: BTreeMap<String, Predictor>,
    /// Each terrain's mean `T_V` on the training world (`labels_per_increment`), for
    /// `label-oracle`.
    pub label_means: BTreeMap<String, f64>,
}

/// How the learned methods' features were computed (`eval.json` `features`).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct FeatureStats {
    /// Camera frames of the drives run through the backbone.
    pub computed: u64,
    /// Requests served from the cache (the second and later learned methods of a drive).
    pub reused: u64,
    /// Largest cache (bytes: one drive's features).
    pub peak_bytes: usize,
}

/// Wall-clock parts of the run (s).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timing {
    pub wall_s: f64,
    pub simulate_s: f64,
    pub map_s: f64,
    pub plan_s: f64,
    /// Training and scoring the learned methods' heads ([`all::run_all`]).
    pub vision_s: f64,
}

/// `DIR/eval.json` (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub robot: String,
    pub seed: u64,
    /// The visual backbone of learned methods (`--model`), null for geometry and oracle.
    pub backbone: Option<String>,
    pub methods: BTreeMap<String, MethodResult>,
    pub timing: Timing,
    /// Feature sharing of the learned methods (absent without any).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub features: Option<FeatureStats>,
    /// How `u` is normalised ([`EFFORT_SCALE`]).
    pub effort_scale: &'static str,
}

/// The effort scale of `effort` and `epl` (`eval.json` `effort_scale`).
pub const EFFORT_SCALE: &str =
    "min-max: u = (power - min) / (max - min) over the robot's terrains (easiest 0, hardest 1)";

/// Fills every method's [`EnvResult::capture`] from the euclidean and oracle efforts.
pub fn fill_capture(methods: &mut BTreeMap<String, MethodResult>) {
    let effort = |m: &BTreeMap<String, MethodResult>, name: &str, env: &str| {
        m.get(name).and_then(|r| r.envs.get(env)).map(|e| e.effort)
    };
    let envs: Vec<String> = methods
        .values()
        .flat_map(|m| m.envs.keys().cloned())
        .collect();
    for env in envs {
        let (Some(e), Some(o)) = (
            effort(methods, "euclidean", &env),
            effort(methods, "oracle", &env),
        ) else {
            continue;
        };
        let saved = e - o;
        for m in methods.values_mut() {
            if let Some(r) = m.envs.get_mut(&env) {
                r.capture = (saved > 1e-12).then(|| (e - r.effort) / saved);
            }
        }
    }
}

/// The methods `cotrate eval` knows without a head of their own (`label-oracle` takes the
/// labels of the learned methods' training run: it needs one of them beside it).
pub const METHODS: [&str; 3] = ["euclidean", "oracle", LABEL_ORACLE];

/// The method planning on the training world's per-terrain mean labels painted on the
/// ground truth ([`oracle::Oracle::from_labels`]).
pub const LABEL_ORACLE: &str = "label-oracle";

/// Settings of one `cotrate eval`.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    pub robot: Robot,
    pub seed: u64,
    pub out_dir: PathBuf,
    pub methods: Vec<String>,
    /// Backbone of learned methods (recorded; the methods here need none).
    pub model: Option<PathBuf>,
    /// Length of each environment's drive (s of simulated time).
    pub seconds: f64,
    /// Keep the simulated logs `DIR/E1.mcap` ... (default: removed after scoring).
    pub keep_logs: bool,
    /// The environments driven (default [`ENVS`]).
    pub envs: Vec<Scenario>,
}

/// The environments, in order.
pub const ENVS: [Scenario; 3] = [Scenario::E1, Scenario::E2, Scenario::E3];

/// Length of each E1-E3 drive of `cotrate eval` (s).
pub const DRIVE_SECONDS: f64 = 200.0;

/// The simulated-robot profile of `robot`.
pub fn robot_profile(robot: Robot) -> &'static str {
    match robot {
        Robot::Spot => "spot-sim",
        Robot::Husky => "husky-sim",
    }
}

/// Simulates, maps, plans and scores every environment for every method (a learned one
/// by its head in `learned`); writes `DIR/eval.json`, `DIR/E1.png` ... (ground truth with
/// every method's paths) and `DIR/map-E1-METHOD.png` ... (each method's 2.5-D map).
/// `progress(done, total, what)` after each step.
pub fn run_eval(
    cfg: &EvalConfig,
    profile: &Profile,
    mut learned: Option<&mut LearnedHeads>,
    progress: &mut dyn FnMut(u64, u64, &str),
) -> Result<EvalReport, RuntimeError> {
    for m in &cfg.methods {
        let has_head = learned.as_ref().is_some_and(|l| l.heads.contains_key(m));
        if m == LABEL_ORACLE && learned.is_none() {
            return Err(RuntimeError::Eval {
                reason: format!(
                    "`{LABEL_ORACLE}` plans on the learned methods' training labels: \
                     name a learned method beside it"
                ),
            });
        }
        if !METHODS.contains(&m.as_str()) && !has_head {
            return Err(RuntimeError::Eval {
                reason: format!(
                    "unknown method `{m}` (known: {}, and the learned methods with a head)",
                    METHODS.join(", ")
                ),
            });
        }
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RuntimeError::Io { path, source }
    };
    std::fs::create_dir_all(&cfg.out_dir).map_err(io(&cfg.out_dir))?;
    let wall = Instant::now();
    let mut timing = Timing::default();
    let mut methods: BTreeMap<String, MethodResult> = cfg
        .methods
        .iter()
        .map(|m| {
            let r = MethodResult {
                envs: BTreeMap::new(),
                vision: None,
            };
            (m.clone(), r)
        })
        .collect();
    let total = (cfg.envs.len() * (1 + cfg.methods.len())) as u64;
    let mut done = 0u64;
    for &env in &cfg.envs {
        let log = cfg.out_dir.join(format!("{}.mcap", env.name()));
        progress(done, total, &format!("{} simulate", env.name()));
        let t0 = Instant::now();
        let sim = SimConfig {
            robot: cfg.robot,
            scenario: env,
            seconds: cfg.seconds,
            seed: cfg.seed,
            ..SimConfig::default()
        };
        cotrate_sim::simulate(&sim, &log, &mut |_| {}).map_err(|e| RuntimeError::Eval {
            reason: format!("simulating {}: {e}", env.name()),
        })?;
        timing.simulate_s += t0.elapsed().as_secs_f64();
        let gt = nav::read_truth(&log)?;
        done += 1;
        let mut pictures = Vec::new();
        for name in &cfg.methods {
            progress(done, total, &format!("{} {name}", env.name()));
            let t0 = Instant::now();
            let euclidean = name == "euclidean";
            let plan = if euclidean {
                PlanConfig {
                    w_trav: 0.0,
                    ..profile.plan
                }
            } else {
                profile.plan
            };
            let mut oracle = match (name.as_str(), learned.as_deref()) {
                (LABEL_ORACLE, Some(l)) => oracle::Oracle::from_labels(&gt, &l.label_means),
                _ => oracle::Oracle::new(&gt),
            };
            let mut head;
            let source: Option<&mut dyn TravSource> = match name.as_str() {
                "euclidean" => None,
                "oracle" | LABEL_ORACLE => Some(&mut oracle),
                _ => {
                    let l = learned.as_deref_mut().ok_or_else(|| RuntimeError::Eval {
                        reason: format!("no head for `{name}`"),
                    })?;
                    let predictor = l.heads.get_mut(name).ok_or_else(|| RuntimeError::Eval {
                        reason: format!("no head for `{name}`"),
                    })?;
                    head = learned::LearnedSource::new(predictor, &mut l.cache)?;
                    Some(&mut head)
                }
            };
            let mut drive = nav::drive(&log, profile, &plan, source)?;
            timing.map_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let (result, points) = nav::score(&mut drive, &gt, !euclidean);
            timing.plan_s += t0.elapsed().as_secs_f64();
            let png = cfg.out_dir.join(format!("map-{}-{name}.png", env.name()));
            let title = format!(
                "{} {} seed {}: 2.5-D map of the {:.0} s drive, {name} paths",
                cfg.robot.name(),
                env.name(),
                cfg.seed,
                cfg.seconds
            );
            plot::map_png(&png, &title, drive.group.elevation(), &points)?;
            pictures.push((name.clone(), points));
            if let Some(m) = methods.get_mut(name) {
                m.envs.insert(env.name().to_string(), result);
            }
            done += 1;
        }
        let drawn: Vec<plot::MethodPaths> = pictures
            .iter()
            .map(|(name, paths)| plot::MethodPaths {
                name,
                paths: paths.clone(),
            })
            .collect();
        let png = cfg.out_dir.join(format!("{}.png", env.name()));
        plot::env_png(&png, env, cfg.seed, &drawn)?;
        if let Some(l) = learned.as_deref_mut() {
            l.cache.clear();
        }
        if !cfg.keep_logs {
            std::fs::remove_file(&log).map_err(io(&log))?;
        }
    }
    progress(total, total, "done");
    fill_capture(&mut methods);
    timing.wall_s = wall.elapsed().as_secs_f64();
    let report = EvalReport {
        robot: cfg.robot.name().to_string(),
        seed: cfg.seed,
        backbone: cfg.model.as_ref().map(|m| m.display().to_string()),
        methods,
        timing,
        features: learned.map(|l| FeatureStats {
            computed: l.cache.computed,
            reused: l.cache.reused,
            peak_bytes: l.cache.peak_bytes,
        }),
        effort_scale: EFFORT_SCALE,
    };
    write_report(&cfg.out_dir, &report)?;
    Ok(report)
}

/// `DIR/eval.json`.
pub fn write_report(dir: &Path, report: &EvalReport) -> Result<(), RuntimeError> {
    let json = dir.join("eval.json");
    let text = serde_json::to_string_pretty(report).map_err(|e| RuntimeError::Eval {
        reason: format!("eval.json: {e}"),
    })?;
    std::fs::write(&json, text + "\n").map_err(|source| RuntimeError::Io { path: json, source })
}
