//! The `cotrate features` and `cotrate bench backbone` commands as library functions, with
//! their clap argument structs, so the `cotrate` binary only wires them in.
//!
//! * `features --model FILE --input-npy IN.npy --out OUT.npy`: raw NCHW float32 in, the raw
//!   model output [1, N, D] out, for numeric comparison against onnxruntime / PyTorch.
//! * `features --model FILE --image FILE.png --size 224 --out OUT.npy`: the contract's
//!   preprocessing (resize to size x size, or `--width`, ImageNet normalisation), then the
//!   patch grid [H/16, W/16, D].
//! * `bench backbone --model FILE --height H --width W [--threads N] --json FILE`: median and
//!   minimum wall time of one inference (raw tokens, no preprocessing) after warm-up,
//!   printed and written as `{"median_ms","min_ms","runs","threads"}` (plus the variant).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use crate::npy::{read_npy, write_npy, NpyArray};
use crate::{Backbone, BackboneError, BackboneOptions};

/// Arguments of `cotrate features`.
#[derive(Debug, Clone, clap::Args)]
pub struct FeaturesArgs {
    /// ONNX backbone following models/MODEL_CARD.md.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Raw NCHW float32 input [1, 3, H, W]; the raw output [1, N, D] is written.
    #[arg(
        long,
        value_name = "IN.npy",
        conflicts_with = "image",
        required_unless_present = "image"
    )]
    pub input_npy: Option<PathBuf>,
    /// Image file (PNG); the patch grid [H/16, W/16, D] is written.
    #[arg(long, value_name = "FILE")]
    pub image: Option<PathBuf>,
    /// Model input height (and width unless --width) for --image, a multiple of 16.
    #[arg(long, default_value_t = 224)]
    pub size: usize,
    /// Model input width for --image, a multiple of 16 (default: --size).
    #[arg(long)]
    pub width: Option<usize>,
    /// Output .npy file.
    #[arg(long, value_name = "OUT.npy")]
    pub out: PathBuf,
    /// Threads for tract's kernels (above 1 needs the `multithread` feature, on by default).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Apply tract's transformers_detect_all rewrite before optimising.
    #[arg(long)]
    pub transformers: bool,
    /// Run in float16 (tract f32_to_f16), to measure its accuracy cost.
    #[arg(long)]
    pub f16: bool,
    /// Edit the instruction set tract's kernels use, e.g. `-avx512f` (tract's TRACT_CPU_ISA).
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    pub tract_isa: Option<String>,
}

/// Arguments of `cotrate bench backbone`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchBackboneArgs {
    /// ONNX backbone following models/MODEL_CARD.md.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Input height in pixels (multiple of 16).
    #[arg(long, default_value_t = 224)]
    pub height: usize,
    /// Input width in pixels (multiple of 16).
    #[arg(long, default_value_t = 224)]
    pub width: usize,
    /// Threads for tract's kernels (above 1 needs the `multithread` feature, on by default).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Timed runs after warm-up.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Untimed warm-up runs.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Apply tract's transformers_detect_all rewrite before optimising.
    #[arg(long)]
    pub transformers: bool,
    /// Run in float16 (tract f32_to_f16).
    #[arg(long)]
    pub f16: bool,
    /// Where to write the JSON result.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also print the time per tract operator kind (node-by-node profile over `--runs`).
    #[arg(long)]
    pub profile: bool,
    /// Edit the instruction set tract's kernels use, e.g. `-avx512f` (tract's TRACT_CPU_ISA).
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    pub tract_isa: Option<String>,
}

/// Runs `cotrate features`.
pub fn run_features(args: &FeaturesArgs) -> anyhow::Result<()> {
    if let Some(spec) = &args.tract_isa {
        crate::set_tract_isa(spec)?;
    }
    let options = BackboneOptions {
        threads: args.threads,
        transformers: args.transformers,
        f16: args.f16,
        ..BackboneOptions::default()
    };
    match (&args.input_npy, &args.image) {
        (Some(input), None) => {
            let array = read_npy(input)?;
            if array.shape.len() != 4 || array.shape[0] != 1 || array.shape[1] != 3 {
                return Err(BackboneError::ShapeMismatch {
                    what: "--input-npy tensor (must be [1, 3, H, W])",
                    expected: vec![1, 3, 0, 0],
                    found: array.shape.clone(),
                }
                .into());
            }
            let size = (array.shape[2], array.shape[3]);
            let mut backbone = Backbone::load(
                &args.model,
                &BackboneOptions {
                    input_size: Some(size),
                    ..options
                },
            )?;
            let mut tokens = vec![0.0; backbone.tokens_len()];
            backbone.run_tokens(&array.data, &mut tokens)?;
            let shape = vec![1, backbone.token_count(), backbone.model_dim()];
            println!(
                "{}: tokens {:?} -> {}",
                input.display(),
                shape,
                args.out.display()
            );
            write_npy(
                &args.out,
                &NpyArray {
                    shape,
                    data: tokens,
                },
            )?;
        }
        (None, Some(image_path)) => {
            let size = (args.size, args.width.unwrap_or(args.size));
            let image = image::open(image_path)
                .map_err(|e| BackboneError::ImageDecode {
                    path: image_path.clone(),
                    reason: e.to_string(),
                })?
                .to_rgb8();
            let mut backbone = Backbone::load(
                &args.model,
                &BackboneOptions {
                    input_size: Some(size),
                    ..options
                },
            )?;
            let mut features = vec![0.0; backbone.features_len()];
            backbone.features_image(&image, &mut features)?;
            let (gh, gw) = backbone.grid();
            let shape = vec![gh, gw, backbone.dim()];
            println!(
                "{} ({}x{}): patch features {:?} -> {}",
                image_path.display(),
                image.width(),
                image.height(),
                shape,
                args.out.display()
            );
            write_npy(
                &args.out,
                &NpyArray {
                    shape,
                    data: features,
                },
            )?;
        }
        _ => anyhow::bail!("give exactly one of --input-npy or --image"),
    }
    Ok(())
}

/// The result of `cotrate bench backbone`.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Median wall time of one inference, milliseconds.
    pub median_ms: f64,
    /// Fastest inference, milliseconds.
    pub min_ms: f64,
    /// Timed runs.
    pub runs: usize,
    /// Kernel threads.
    pub threads: usize,
}

/// Times `args.runs` inferences after `args.warmup` and returns the statistics.
pub fn bench_backbone(args: &BenchBackboneArgs) -> anyhow::Result<BenchResult> {
    anyhow::ensure!(args.runs > 0, "--runs must be at least 1");
    if let Some(spec) = &args.tract_isa {
        crate::set_tract_isa(spec)?;
    }
    let options = BackboneOptions {
        input_size: Some((args.height, args.width)),
        threads: args.threads,
        transformers: args.transformers,
        f16: args.f16,
        ..BackboneOptions::default()
    };
    let mut backbone = Backbone::load(&args.model, &options)
        .with_context(|| format!("loading {}", args.model.display()))?;
    // A fixed pseudo-random input: timing must not depend on the data, but zeros could take
    // denormal-free shortcuts that real images do not.
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let input: Vec<f32> = (0..backbone.input_len())
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 4.0 - 2.0
        })
        .collect();
    let mut tokens = vec![0.0; backbone.tokens_len()];
    for _ in 0..args.warmup {
        backbone.run_tokens(&input, &mut tokens)?;
    }
    let mut times = Vec::with_capacity(args.runs);
    for _ in 0..args.runs {
        let start = Instant::now();
        backbone.run_tokens(&input, &mut tokens)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    if args.profile {
        let ops = backbone.profile_ops(&input, args.runs)?;
        let total: f64 = ops.iter().map(|o| o.ms_per_run).sum();
        println!(
            "profile ({} runs, node by node): {total:.2} ms per run",
            args.runs
        );
        for op in &ops {
            println!(
                "  {:<28} {:>4} calls {:>9.2} ms {:>5.1}%",
                op.op,
                op.calls_per_run,
                op.ms_per_run,
                100.0 * op.ms_per_run / total
            );
        }
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median_ms = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    Ok(BenchResult {
        median_ms,
        min_ms: times[0],
        runs: n,
        threads: args.threads.max(1),
    })
}

/// Runs `cotrate bench backbone`: prints the result and writes it as JSON.
pub fn run_bench_backbone(args: &BenchBackboneArgs) -> anyhow::Result<()> {
    let result = bench_backbone(args)?;
    let variant = match (args.transformers, args.f16) {
        (false, false) => "tract",
        (true, false) => "tract+transformers",
        (false, true) => "tract+f16",
        (true, true) => "tract+transformers+f16",
    };
    let json = serde_json::json!({
        "median_ms": result.median_ms,
        "min_ms": result.min_ms,
        "runs": result.runs,
        "threads": result.threads,
        "engine": variant,
        "tract_isa": args.tract_isa,
        "height": args.height,
        "width": args.width,
        "model": args.model.display().to_string(),
    });
    println!(
        "bench backbone {variant} {}x{} threads {}: median {:.2} ms, min {:.2} ms over {} runs",
        args.height, args.width, result.threads, result.median_ms, result.min_ms, result.runs
    );
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
