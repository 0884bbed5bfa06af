//! The learner's job contract: a job whose loss turns non-finite is rolled back (the state is
//! exactly as before it) and the next job trains; `job_steps` predicts the steps `learn`
//! takes; the reference latent is re-encoded under the new encoder after an online job if
//! and only if the profile refreshes it.

mod common;

use cotrate_core::learner::{job_steps, Phase, VaeLearner};
use cotrate_core::profile::Profile;
use cotrate_core::window_set::{WindowMeta, WindowSet};
use cotrate_core::CoreError;

/// husky-borealtc shrunk to a quick test: W = 20 rows of 3 VAE channels, small batches, an
/// online rate high enough that one job visibly moves the encoder.
fn small_profile(refresh_reference: bool) -> Profile {
    let mut p = common::husky_borealtc();
    p.window.rows = 20;
    p.window.stride = 5;
    p.vae_channels = Some(vec!["az".into(), "curL".into(), "curR".into()]);
    p.vae.batch = 8;
    p.vae.base_epochs = 2;
    p.vae.online_lr = 1e-2;
    p.score.refresh_reference = refresh_reference;
    p.validate().unwrap();
    p
}

/// `n` windows of a smooth seeded signal (times 0.05 s apart), `scale` times its size;
/// the first `reference` of them flagged as reference-terrain windows.
fn windows(p: &Profile, n: usize, phase: f32, scale: f32, reference: usize) -> WindowSet {
    let wl = p.w() * p.vae_s();
    let mut set = WindowSet::new(wl, n);
    for k in 0..n {
        let w: Vec<f32> = (0..wl)
            .map(|i| scale * ((i as f32 * 0.37 + k as f32 * 0.11 + phase).sin() + 0.1))
            .collect();
        let meta = WindowMeta {
            t_end: k as f64 * 0.05,
            segment: 0,
            reference: k < reference,
        };
        set.push(&w, meta).unwrap();
    }
    set
}

fn learner(refresh: bool) -> (Profile, VaeLearner) {
    let p = small_profile(refresh);
    let mut l = VaeLearner::new(&p, 64, 7).unwrap();
    let base = windows(&p, 40, 0.0, 1.0, 10);
    let report = l.learn(&base, Phase::Base).unwrap();
    assert_eq!(report.steps, job_steps(&p.vae, Phase::Base, 40, false));
    assert_eq!(report.steps, 2 * 5);
    assert_eq!(l.state().reference_windows.len(), 10);
    (p, l)
}

#[test]
fn a_non_finite_job_is_rolled_back_and_the_next_job_trains() {
    let (p, mut l) = learner(true);
    let before = l.state().clone();
    let poisoned = windows(&p, 20, 1.0, 1e20, 0);
    assert_eq!(
        l.learn(&poisoned, Phase::Online),
        Err(CoreError::NonFinite {
            what: "VAE training loss"
        })
    );
    assert!(*l.state() == before, "a failed job leaves no trace");
    let fine = windows(&p, 20, 2.0, 1.0, 0);
    let report = l.learn(&fine, Phase::Online).unwrap();
    assert_eq!(report.steps, job_steps(&p.vae, Phase::Online, 20, true));
    assert!(report.steps >= 3, "{report:?}");
    assert_ne!(l.params(), &before.params);
}

#[test]
fn the_reference_follows_the_encoder_only_when_refreshed() {
    for refresh in [false, true] {
        let (p, mut l) = learner(refresh);
        let base_ref = l.reference().unwrap().clone();
        l.learn(&windows(&p, 30, 3.0, 2.0, 0), Phase::Online)
            .unwrap();
        let after = l.reference().unwrap().clone();
        assert_eq!(after.count(), base_ref.count());
        assert_eq!(after != base_ref, refresh, "refresh = {refresh}");
        // Either way, P_A is the mean latent of the kept reference windows under the
        // weights it was last encoded with: the current ones when refreshed.
        let kept = l.state().reference_windows.clone();
        let mut mu = vec![0.0; l.shape().latent];
        let mut mean = vec![0.0f64; mu.len()];
        for i in 0..kept.len() {
            l.encode(kept.window(i), &mut mu).unwrap();
            mean.iter_mut()
                .zip(&mu)
                .for_each(|(m, &x)| *m += f64::from(x));
        }
        let current: Vec<f32> = mean
            .iter()
            .map(|m| (m / kept.len() as f64) as f32)
            .collect();
        let close = current
            .iter()
            .zip(after.mean().unwrap())
            .all(|(c, a)| (c - a).abs() < 1e-6);
        assert_eq!(
            close, refresh,
            "refresh = {refresh}: {current:?} vs {after:?}"
        );
    }
}
