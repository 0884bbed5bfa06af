//! Guards the cost of one executive cycle in steady state (after base training, scoring on):
//! draining one base period of samples into the sync stage, the window ring, VAE encoding of
//! the due window, the latent score (the profile's metric), trailing minimum and output.
//! Regressions here eat into the realtime budget of the proprio rate group (20 ms at the
//! Jackal's 50 Hz).

use criterion::{criterion_group, criterion_main, Criterion};

use cotrate_adapters::profile::load_profile;
use cotrate_runtime::executive::{Executive, ExecutiveConfig, Sample};

fn feed(exec: &mut Executive, s: usize, k: u64, dt: f64) {
    let t = k as f64 * dt;
    exec.advance_to(t).expect("cycle");
    for c in 0..s {
        let v = ((t * (1.0 + c as f64)).sin() + 0.05 * ((k * 7 + c as u64) % 11) as f64) as f32;
        exec.push_sample(Sample {
            channel: c as u16,
            t,
            value: v,
        });
    }
}

fn bench(c: &mut Criterion) {
    for name in ["jackal", "spot"] {
        let mut profile = load_profile(name).expect("bundled profile");
        // Keep the bench's warm-up short: base-train on the first few seconds of input.
        profile.schedule.base_train_s =
            profile.window.rows as f64 / profile.window.base_rate_hz + 4.0;
        profile.schedule.reference_end_s = profile.schedule.base_train_s;
        profile.vae.base_epochs = 1;
        // No online jobs while measuring: the bench times the cycle, not the trainer. (With
        // 3600 s, criterion's many iterations passed an hour of log time, and the
        // deterministic adoption then waited for a job of the whole hour: a 10x outlier
        // mode.)
        profile.schedule.online_period_s = 1.0e9;
        let s = profile.s();
        let dt = 1.0 / profile.window.base_rate_hz;
        let mut exec = Executive::new(&profile, ExecutiveConfig::default()).expect("executive");
        let mut k = 0u64;
        while exec.counters().windows_scored == 0 {
            feed(&mut exec, s, k, dt);
            exec.drain_outputs(|_, _| {});
            k += 1;
        }
        let stride = profile.window.stride as u64;
        c.bench_function(&format!("executive_cycle_{name}_avg_over_stride"), |b| {
            b.iter(|| {
                // One stride of cycles, so exactly one window is encoded per iteration.
                for _ in 0..stride {
                    feed(&mut exec, s, k, dt);
                    k += 1;
                }
                exec.drain_outputs(|_, _| {});
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
