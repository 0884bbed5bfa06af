//! Guards the speed of the score VAE (paper, "Technical Approach"): one full training step
//! (batch 128 pairs, both windows of every VICReg pair forward and backward, all four losses,
//! Adam) for the paper's Spot (W=100, S=129) and Husky (W=1000, S=33) shapes, one
//! `VaeEncoder::encode`, and our conv GEMM kernel against the `gemm` and `matrixmultiply`
//! crates on the first convolution's shape (why we keep our own: see `vae::gemm`).
//! Compare with `bench/pytorch_vae_step.py`; numbers in BENCHMARKS.md.
//!
//! `cargo bench -p cotrate-core --bench vae_step` (VAE_BENCH_THREADS=1 for one thread).

use std::hint::black_box;
use std::time::Duration;

use cotrate_core::vae::gemm::gemm_nn;
use cotrate_core::vae::{
    paper_spec, Adam, TrainBatch, VaeEncoder, VaeParams, VaeShape, VaeTrainer,
};
use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const BATCH: usize = 128;

fn shapes() -> [(&'static str, VaeShape); 2] {
    [
        ("spot", VaeShape::paper_spot()),
        ("husky", VaeShape::paper_husky()),
    ]
}

fn random_batch(shape: VaeShape, rng: &mut ChaCha8Rng) -> TrainBatch {
    let mut b = TrainBatch::new(shape, BATCH);
    b.len = BATCH;
    for v in b.anchors.iter_mut().chain(b.positives.iter_mut()) {
        *v = rng.gen_range(-1.0..1.0);
    }
    for i in (0..BATCH).step_by(5) {
        b.inc_mask[i] = true;
    }
    b
}

fn bench_step(c: &mut Criterion) {
    let threads = std::env::var("VAE_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let mut g = c.benchmark_group("vae_step");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(12))
        .warm_up_time(Duration::from_secs(2));
    for (name, shape) in shapes() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let batch = random_batch(shape, &mut rng);
        let mut params = VaeParams::init(shape, 1);
        let mut adam = Adam::new(&params);
        let mut trainer = VaeTrainer::with_threads(shape, BATCH, threads).unwrap();
        let spec = paper_spec();
        g.bench_function(format!("{name}/b{BATCH}/t{threads}"), |b| {
            b.iter(|| {
                trainer
                    .step(&mut params, &mut adam, &batch, 1e-5, &spec, &mut rng)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn bench_encode(c: &mut Criterion) {
    let mut g = c.benchmark_group("vae_encode");
    for (name, shape) in shapes() {
        let params = VaeParams::init(shape, 1);
        let mut enc = VaeEncoder::new(shape);
        let window: Vec<f32> = (0..shape.window_len())
            .map(|i| ((i % 13) as f32 - 6.0) / 6.0)
            .collect();
        let mut mu = vec![0.0; shape.latent];
        g.bench_function(name, |b| {
            b.iter(|| enc.encode(&params, black_box(&window), &mut mu).unwrap())
        });
    }
    g.finish();
}

/// The first convolution's forward GEMM (im2col view, row stride S), single thread.
fn bench_gemm_backends(c: &mut Criterion) {
    let mut g = c.benchmark_group("conv1_gemm");
    for (name, sh) in shapes() {
        let (m, k, n, lda) = (sh.t1(), sh.k1 * sh.s, sh.c1, sh.s);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let a: Vec<f32> = (0..sh.window_len())
            .map(|_| rng.gen_range(-1.0..1.0))
            .collect();
        let w: Vec<f32> = (0..k * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let mut y = vec![0.0f32; m * n];
        g.bench_function(format!("{name}/ours"), |b| {
            b.iter(|| gemm_nn(m, n, k, black_box(&a), lda, &w, &mut y, n, false))
        });
        g.bench_function(format!("{name}/gemm-0.19"), |b| {
            b.iter(|| unsafe {
                gemm::gemm(
                    m,
                    n,
                    k,
                    y.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    black_box(a.as_ptr()),
                    1,
                    lda as isize,
                    w.as_ptr(),
                    1,
                    n as isize,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    gemm::Parallelism::None,
                )
            })
        });
        g.bench_function(format!("{name}/matrixmultiply-0.3"), |b| {
            b.iter(|| unsafe {
                matrixmultiply::sgemm(
                    m,
                    k,
                    n,
                    1.0,
                    black_box(a.as_ptr()),
                    lda as isize,
                    1,
                    w.as_ptr(),
                    n as isize,
                    1,
                    0.0,
                    y.as_mut_ptr(),
                    n as isize,
                    1,
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_step, bench_encode, bench_gemm_backends);
criterion_main!(benches);
