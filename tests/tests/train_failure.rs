//! A training job whose data makes the loss non-finite is a counted, skipped job with its
//! cause kept, not a dead trainer: later jobs still train and are adopted.
//!
//! The real Jackal log drives the executive; between 22 s and 26 s of log time (inside the
//! first online period, after base training at 20 s) every IMU sample is scaled by 1e20,
//! so the first online job's windows overflow the loss.

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_core::CoreError;
use cotrate_runtime::executive::{Executive, ExecutiveConfig, Sample};
use cotrate_tests::jackal_log;

#[test]
fn a_non_finite_job_is_counted_and_later_jobs_still_adopt() {
    let profile = load_profile("jackal").unwrap();
    let imu: Vec<u16> = (0..profile.s() as u16)
        .filter(|&c| profile.channels[c as usize].topic == "/imu/data")
        .collect();
    let mut log = McapLog::open(jackal_log(), &profile).unwrap();
    let mut exec = Executive::new(&profile, ExecutiveConfig::default()).unwrap();
    let mut values = Vec::new();
    let mut t0 = None;
    let mut adoptions_when_failed = None;
    while let Some((_, t_ns)) = log.next_stamped(&mut values) {
        let t = t_ns as f64 * 1e-9;
        let rel = t - *t0.get_or_insert(t);
        exec.advance_to(t).unwrap();
        for &(channel, value) in &values {
            let poisoned = (22.0..26.0).contains(&rel) && imu.contains(&channel);
            let value = if poisoned { value * 1e20 } else { value };
            exec.push_sample(Sample { channel, t, value });
        }
        if adoptions_when_failed.is_none() && exec.counters().train_jobs_failed > 0 {
            adoptions_when_failed = Some(exec.counters().weight_adoptions);
        }
        exec.drain_outputs(|_, _| {});
    }
    exec.finish().unwrap();
    let c = exec.counters();
    assert_eq!(c.train_jobs_failed, 1, "{c:?}");
    assert_eq!(
        exec.last_train_failure(),
        Some(&CoreError::NonFinite {
            what: "VAE training loss"
        })
    );
    // The base job was adopted before the failure, and at least one online job after it.
    assert_eq!(adoptions_when_failed, Some(1), "{c:?}");
    assert!(c.weight_adoptions >= 2, "{c:?}");
    // Every job but possibly the last one (due after the log ends) came back.
    let settled = c.weight_adoptions + c.train_jobs_failed;
    assert!(
        settled <= c.train_jobs && settled + 1 >= c.train_jobs,
        "{c:?}"
    );
    assert!(c.windows_scored > 100, "{c:?}");
}
