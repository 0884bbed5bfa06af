//! # cotrate (runtime) — the cyclic executive, trainer thread, checkpoints and CLI
//!
//! | module | owns |
//! |---|---|
//! | [`executive`] | the cyclic executive: rate groups, bounded queues, weight hand-over |
//! | [`trainer`] | the score-VAE trainer on its own lower-priority thread |
//! | [`bench`] | timed training steps for `cotrate bench vae-step` |
//! | [`bench_map`], [`bench_plan`] | `cotrate bench map` (voxel fusion) and `bench plan` (A* vs `pathfinding`, map + plan cycle) |
//! | [`eval`] | `cotrate eval`: E1-E3 navigation drives, methods, effort / EPL / mIoU, pictures |
//! | [`out_mcap`] | `run --out-mcap`: /cotrate/map (GridMap), /cotrate/costmap, /cotrate/path |
//! | [`map_group`] | the LiDAR and planning rate groups: voxel map, 2.5-D map, A* |
//! | [`checkpoint`] | atomic checkpoints of all learned and executive state |
//! | [`digest`] | the output digest that proves replay determinism |
//! | [`replay`] | driving the executive from a log (`cotrate run`) |
//! | [`score_eval`] | the paper's score-quality protocol on labelled runs |
//! | [`plot`] | PNG pictures of score distributions |

pub mod bench;
pub mod bench_map;
pub mod bench_plan;
pub mod checkpoint;
pub mod digest;
pub mod error;
pub mod eval;
pub mod executive;
pub mod map_group;
pub mod out_mcap;
pub mod plot;
pub mod replay;
pub mod score_eval;
pub mod trainer;

pub use error::RuntimeError;
