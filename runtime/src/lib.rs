//! # cotrate (runtime) — the cyclic executive, trainer thread, checkpoints and CLI
//!
//! | module | owns |
//! |---|---|
//! | [`executive`] | the cyclic executive: rate groups, bounded queues, weight hand-over |
//! | [`trainer`] | the score-VAE trainer on its own lower-priority thread |
//! | [`vision_group`] | the vision rate group: backbone, keyframes, footprints, masks, head inference, head jobs |
//! | [`eval_vision`] | `cotrate eval`: the four continual methods, 2-D mIoU, forgetting curves |
//! | [`head_trainer`] | the visual head's trainer on its own lower-priority thread |
//! | [`bench`] | timed training steps for `cotrate bench vae-step` |
//! | [`bench_cycle`] | `cotrate bench cycle`: a log replayed as fast as possible, trainer busy and idle, per-group timing |
//! | [`bench_map`], [`bench_plan`] | `cotrate bench map` (voxel fusion) and `bench plan` (A* vs `pathfinding`, map + plan cycle) |
//! | [`eval`] | `cotrate eval`: E1-E3 navigation drives, methods, effort / EPL / mIoU, pictures |
//! | [`live`] | (feature `ros2`) `cotrate live`: the executive fed from a ROS 2 graph |
//! | [`live_out`] | (feature `ros2`) the live output topics, with the MCAP outputs' encoders |
//! | [`live_diag`] | `/diagnostics` of `cotrate live`: a DiagnosticArray per second, one status per rate group |
//! | [`out_mcap`] | `run --out-mcap`: /cotrate/map (GridMap), /cotrate/costmap, /cotrate/path |
//! | [`map_group`] | the LiDAR and planning rate groups: voxel map, 2.5-D map, A* |
//! | [`checkpoint`] | atomic checkpoints of all learned and executive state |
//! | [`digest`] | the output digest that proves replay determinism |
//! | [`replay`] | driving the executive from a log (`cotrate run`) |
//! | [`score_eval`] | the paper's score-quality protocol on labelled runs |
//! | [`out_vision`] | `--out-mcap`: `/cotrate/traversability` (32FC1) and `/cotrate/score` |
//! | [`timing`] | execution time per rate group: log-bucket histograms, budgets, overruns; thread placement |
//! | [`plot`] | PNG pictures of score distributions |

pub mod bench;
pub mod bench_cycle;
pub mod bench_map;
pub mod bench_plan;
pub mod checkpoint;
pub mod demo;
pub mod digest;
pub mod error;
pub mod eval;
pub mod eval_vision;
pub mod executive;
pub mod head_trainer;
#[cfg(feature = "ros2")]
pub mod live;
pub mod live_diag;
#[cfg(feature = "ros2")]
pub mod live_out;
pub mod map_group;
pub mod out_mcap;
pub mod out_vision;
pub mod plot;
pub mod replay;
pub mod score_eval;
pub mod timing;
pub mod trainer;
pub mod vision_group;

pub use error::RuntimeError;
