//! Bad input through the whole replay path: truncated and corrupted logs, NaN samples, time
//! going backwards, a missing channel. Each gives a clear error or counted drops, never a
//! panic, and the good data around it is still used.

use cotrate_adapters::profile::load_profile;
use cotrate_runtime::executive::{Executive, ExecutiveConfig, Sample};
use cotrate_runtime::replay::{run_log, RunOptions};
use cotrate_tests::jackal_log;

fn full_run() -> cotrate_runtime::replay::RunReport {
    let profile = load_profile("jackal").unwrap();
    run_log(&profile, &jackal_log(), &RunOptions::default(), &mut |_| {}).unwrap()
}

#[test]
fn truncated_log_reads_what_is_intact() {
    let profile = load_profile("jackal").unwrap();
    let bytes = std::fs::read(jackal_log()).unwrap();
    let full = full_run();
    let dir = tempfile::tempdir().unwrap();
    for frac in [0.1, 0.5, 0.77, 0.95] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let path = dir.path().join(format!("cut-{cut}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        match run_log(&profile, &path, &RunOptions::default(), &mut |_| {}) {
            Ok(r) => {
                assert!(r.counters.messages_read < full.counters.messages_read);
                assert!(
                    r.counters.messages_read > 0,
                    "cut at {frac}: intact chunks must be read"
                );
                // the scores produced from the intact prefix are the uninterrupted run's
                let n = r.scores.len();
                assert_eq!(&r.scores[..n], &full.scores[..n], "cut at {frac}");
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("cut-"), "error must name the file: {msg}");
                assert!(!msg.contains('\n'), "one-line error: {msg}");
            }
        }
    }
}

#[test]
fn corrupted_bytes_never_panic() {
    let profile = load_profile("jackal").unwrap();
    let bytes = std::fs::read(jackal_log()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (k, at) in [bytes.len() / 3, bytes.len() / 2, bytes.len() * 2 / 3]
        .into_iter()
        .enumerate()
    {
        let mut b = bytes.clone();
        for x in &mut b[at..at + 64] {
            *x ^= 0x5a;
        }
        let path = dir.path().join(format!("corrupt-{k}.mcap"));
        std::fs::write(&path, &b).unwrap();
        if let Ok(r) = run_log(&profile, &path, &RunOptions::default(), &mut |_| {}) {
            let total = r.counters.messages_read + r.counters.messages_dropped;
            assert!(r.counters.messages_read > 0);
            assert!(total > 0);
        }
    }
}

/// Feed a synthetic stream with NaNs and a backwards jump straight into the executive.
#[test]
fn nan_and_time_backwards_are_counted_drops() {
    let profile = load_profile("jackal").unwrap();
    let mut exec = Executive::new(&profile, ExecutiveConfig::default()).unwrap();
    let s = profile.s() as u16;
    let dt = 1.0 / profile.window.base_rate_hz;
    let mut nan = 0u64;
    let mut back = 0u64;
    for k in 0..(70.0 / dt) as usize {
        let t = k as f64 * dt;
        exec.advance_to(t).unwrap();
        for c in 0..s {
            let mut v = ((t * (1.0 + c as f64)).sin() + 0.1 * (k % 7) as f64) as f32;
            if k % 97 == 13 && c == 2 {
                v = f32::NAN;
                nan += 1;
            }
            exec.push_sample(Sample {
                channel: c,
                t,
                value: v,
            });
            if k % 501 == 400 && c == 0 {
                exec.push_sample(Sample {
                    channel: c,
                    t: t - 0.5,
                    value: v,
                });
                back += 1;
            }
        }
    }
    exec.finish().unwrap();
    let c = exec.counters();
    assert_eq!(c.sync_dropped, nan + back, "{c:?}");
    assert!(
        c.windows_scored > 0,
        "good data around the bad samples is still scored: {c:?}"
    );
    assert!(c.weight_adoptions >= 1);
}

#[test]
fn missing_channel_is_a_clear_error() {
    let mut profile = load_profile("jackal").unwrap();
    profile.channels[0].topic = "/does_not_exist".into();
    let err = run_log(&profile, &jackal_log(), &RunOptions::default(), &mut |_| {});
    match err {
        Err(e) => assert!(e.to_string().contains("/does_not_exist"), "{e}"),
        Ok(r) => panic!(
            "a profile channel with no topic in the log must be refused: {:?}",
            r.counters
        ),
    }
}
