//! `cotrate demo`, the whole pipeline of the paper's Fig. 1 on a short built-in world: a
//! simulated Spot walks a continual world (asphalt for the reference, then the other
//! terrains); the executive scores its windows with the VAE, labels past camera frames with
//! the scores and trains the visual head online, projects the predictions onto the LiDAR
//! clouds, builds the 2.5-D map and plans back to the start with A* ("Traversability-Aware
//! Navigation"). Everything it published goes into one MCAP beside the input topics
//! ([`cotrate_adapters::mcap_merge`]), so a viewer shows camera, traversability image, map
//! and path together. The metrics table (Table I protocol on the E worlds) is
//! [`crate::eval::all`], run by the CLI after this.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use cotrate_adapters::mcap_merge::{merge, MergeStats};
use cotrate_sim::{Robot, Scenario, SimConfig};

use crate::eval_vision::{eval_profile, CAMERA_HZ};
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::replay::{run_log, RunOptions, RunReport};
use cotrate_runtime::RuntimeError;

/// What the pipeline part of the demo runs on.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    pub out_dir: PathBuf,
    /// Backbone ONNX (the committed self-supervised tiny model by default).
    pub model: PathBuf,
    /// Length of the simulated world (s).
    pub seconds: f64,
    pub seed: u64,
}

/// What [`pipeline`] did (also `DIR/pipeline.json`).
#[derive(Debug, Clone, Serialize)]
pub struct PipelineReport {
    /// The merged log: input topics and `/cotrate/*` outputs.
    pub mcap: PathBuf,
    /// Messages per topic in it.
    pub topics: std::collections::BTreeMap<String, u64>,
    /// The planning goal (m, `odom`): a place the robot walked through (see [`goal_behind`]).
    pub goal: [f64; 2],
    pub run: RunReport,
    pub simulate_s: f64,
    pub run_s: f64,
    pub merge_s: f64,
    /// Files written (the merged log, pictures, JSON).
    pub files: Vec<PathBuf>,
}

/// Nearest and farthest a goal may be from the robot's final position (m): far enough that
/// the path crosses terrain, inside the robot-centred map (40 m square by default).
const GOAL_DISTANCE_M: (f64, f64) = (10.0, 17.0);

/// The goal to plan to: the last odometry position (`pose_topic`, the frame the executive
/// plans in; the simulated odometry drifts away from the true pose) of the log that lies
/// [`GOAL_DISTANCE_M`] from where the robot ends (the farthest point within reach when the
/// walk never got that far): "take me back to where I was", on terrain it has felt.
pub fn goal_behind(log: &Path, pose_topic: &str) -> Result<[f64; 2], RuntimeError> {
    use cotrate_adapters::bulk_reader::{decode_odometry_pose, BulkKind, BulkReader};
    let mut reader = BulkReader::open(log, &[(pose_topic.to_string(), BulkKind::Odometry)])?;
    let mut poses = Vec::new();
    while let Some(m) = reader.next()? {
        let (_, pose) = decode_odometry_pose(m.payload, m.log_time_ns)?;
        poses.push([pose.translation.x, pose.translation.y]);
    }
    let Some(&end) = poses.last() else {
        return Err(RuntimeError::Eval {
            reason: format!("{}: no {pose_topic} to pick a goal from", log.display()),
        });
    };
    let dist = |p: &[f64; 2]| (p[0] - end[0]).hypot(p[1] - end[1]);
    let (near, far) = GOAL_DISTANCE_M;
    let within = poses.iter().rev().find(|p| (near..=far).contains(&dist(p)));
    let fallback = poses
        .iter()
        .filter(|p| dist(p) <= far)
        .max_by(|a, b| dist(a).total_cmp(&dist(b)));
    Ok(*within.or(fallback).unwrap_or(&end))
}

/// Simulates, runs and merges (see the module docs); `progress(stage, fraction)`.
pub fn pipeline(
    opts: &DemoOptions,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<PipelineReport, RuntimeError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RuntimeError::Io { path, source }
    };
    std::fs::create_dir_all(&opts.out_dir).map_err(io(&opts.out_dir))?;
    let world = opts.out_dir.join("world.mcap");
    let outputs = opts.out_dir.join("outputs.mcap");
    let merged = opts.out_dir.join("demo.mcap");
    let sim = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::Continual,
        seconds: opts.seconds,
        seed: opts.seed,
        camera_hz: CAMERA_HZ,
        ..SimConfig::default()
    };
    let t = Instant::now();
    cotrate_sim::simulate(&sim, &world, &mut |f| progress("simulate", f)).map_err(|e| {
        RuntimeError::Eval {
            reason: format!("simulating {}: {e}", world.display()),
        }
    })?;
    let simulate_s = t.elapsed().as_secs_f64();
    // The bundled Spot profile with the schedule of a short log (reference, base training).
    let profile = eval_profile(Robot::Spot, opts.seconds)?;
    let pose_topic = profile
        .pose
        .as_ref()
        .map_or("/odometry", |p| p.topic.as_str());
    let goal = goal_behind(&world, pose_topic)?;
    let map_png = opts.out_dir.join("map.png");
    let run_opts = RunOptions {
        exec: ExecutiveConfig {
            vision_model: Some(opts.model.clone()),
            ..ExecutiveConfig::default()
        },
        goal: Some(goal),
        out_mcap: Some(outputs.clone()),
        keep_map: true,
        ..RunOptions::default()
    };
    let t = Instant::now();
    let run = run_log(&profile, &world, &run_opts, &mut |f| progress("run", f))?;
    crate::map_png::write_final_map(&map_png, &profile.name, &world, &run)?;
    let run_s = t.elapsed().as_secs_f64();
    let scores_png = opts.out_dir.join("scores.png");
    crate::plot::score_timeline(
        &scores_png,
        "demo: Spot continual world, VAE traversability score",
        &run.scores,
    )?;

    let t = Instant::now();
    progress("merge", 0.0);
    let MergeStats { topics, .. } = merge(&[&world, &outputs], &merged)?;
    for f in [&world, &outputs] {
        std::fs::remove_file(f).map_err(io(f))?;
    }
    progress("merge", 1.0);
    let merge_s = t.elapsed().as_secs_f64();
    let json = opts.out_dir.join("pipeline.json");
    let report = PipelineReport {
        mcap: merged.clone(),
        topics,
        goal,
        run,
        simulate_s,
        run_s,
        merge_s,
        files: vec![merged, map_png, scores_png, json.clone()],
    };
    let text = serde_json::to_string_pretty(&report).map_err(|e| RuntimeError::Eval {
        reason: format!("pipeline.json: {e}"),
    })?;
    std::fs::write(&json, text).map_err(io(&json))?;
    Ok(report)
}
