//! Temporary stand-in for the `cotrate` binary's `features` and `bench backbone` commands,
//! until the lead wires [`cotrate_backbone::run_features`] and
//! [`cotrate_backbone::run_bench_backbone`] into `runtime/cli/src/main.rs`.
//!
//! ```text
//! cargo run -p cotrate-backbone --example cotrate_backbone -- features --model models/tiny_dinov3.onnx \
//!     --image ../shared/data/wvn_images/mpi_outdoor_raw.png --size 224 --out /tmp/f.npy
//! cargo run --release -p cotrate-backbone --example cotrate_backbone -- bench backbone \
//!     --model vits16_224x224.onnx --height 224 --width 224 --json /tmp/b.json
//! ```

use clap::{Parser, Subcommand};
use cotrate_backbone::{BenchBackboneArgs, FeaturesArgs};

#[derive(Parser)]
#[command(
    name = "cotrate",
    about = "COTRATE backbone commands (example stand-in)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Backbone features of an image or a raw tensor.
    Features(FeaturesArgs),
    /// Timings printed and written as JSON.
    #[command(subcommand)]
    Bench(Bench),
}

#[derive(Subcommand)]
enum Bench {
    /// Time one backbone inference.
    Backbone(BenchBackboneArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Features(args) => cotrate_backbone::run_features(&args),
        Command::Bench(Bench::Backbone(args)) => cotrate_backbone::run_bench_backbone(&args),
    }
}
