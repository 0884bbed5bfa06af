//! Unit tests of [`super::ChannelSync`] on synthetic signals with known answers.

use super::{feed_merged, ChannelSync, RowMeta, SampleDrop};

struct Rows {
    values: Vec<Vec<f32>>,
    meta: Vec<RowMeta>,
}

fn run(sync: &mut ChannelSync, streams: &[Vec<(f64, f32)>]) -> Rows {
    let mut rows = Rows {
        values: Vec::new(),
        meta: Vec::new(),
    };
    feed_merged(sync, streams, |row, meta| {
        rows.values.push(row.to_vec());
        rows.meta.push(meta);
    });
    rows
}

fn sampled(rate: f64, t0: f64, t1: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f32)> {
    let n = ((t1 - t0) * rate).floor() as usize;
    (0..=n)
        .map(|i| t0 + i as f64 / rate)
        .map(|t| (t, f(t) as f32))
        .collect()
}

fn lin_a(t: f64) -> f64 {
    2.0 * t + 1.0
}
fn lin_b(t: f64) -> f64 {
    -3.0 * t + 0.5
}
fn lin_c(t: f64) -> f64 {
    0.25 * t - 7.0
}

#[test]
fn linear_signals_interpolate_exactly_at_mixed_rates() {
    // 100 Hz, 6.5 Hz and jittered ~33 Hz channels, all linear: every row must be exact.
    let a = sampled(100.0, 0.003, 20.0, lin_a);
    let b = sampled(6.5, 0.05, 20.0, lin_b);
    let c: Vec<(f64, f32)> = (0..650)
        .map(|i| 0.02 + i as f64 * 0.03 + 0.007 * ((i * 7919) % 13) as f64 / 13.0)
        .map(|t| (t, lin_c(t) as f32))
        .collect();
    let mut sync = ChannelSync::with_capacity(3, 100.0, 1.0, 256).unwrap();
    let rows = run(&mut sync, &[a, b, c]);
    assert_eq!(sync.drops().total(), 0);
    // Grid starts at the first grid time when all channels have data (0.05 -> 0.05).
    assert!(
        (rows.meta[0].t - 0.05).abs() < 1e-9,
        "start {}",
        rows.meta[0].t
    );
    assert!(rows.meta.len() > 1900, "rows {}", rows.meta.len());
    for (k, (v, m)) in rows.values.iter().zip(&rows.meta).enumerate() {
        assert!(m.valid);
        assert!((m.t - (5 + k) as f64 * 0.01).abs() < 1e-9);
        for (got, want) in v.iter().zip([lin_a(m.t), lin_b(m.t), lin_c(m.t)]) {
            assert!(
                (f64::from(*got) - want).abs() < 1e-4 * (1.0 + want.abs()),
                "t={} {got} vs {want}",
                m.t
            );
        }
    }
}

#[test]
fn slow_channel_is_piecewise_linear_between_its_samples() {
    // A 6.5 Hz sine sampled at 6.5 Hz is interpolated between its bracketing samples.
    let fast = sampled(100.0, 0.0, 10.0, |t| t);
    let slow = sampled(6.5, 0.0, 10.0, |t| (1.3 * t).sin());
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 256).unwrap();
    let rows = run(&mut sync, &[fast, slow.clone()]);
    assert!(rows.meta.len() > 950);
    for (v, m) in rows.values.iter().zip(&rows.meta) {
        let j = slow.iter().rposition(|s| s.0 <= m.t + 1e-9).unwrap();
        let (ta, va) = slow[j];
        let want = match slow.get(j + 1) {
            Some(&(tb, vb)) => va + ((m.t - ta) / (tb - ta)) as f32 * (vb - va),
            None => va,
        };
        assert!((v[1] - want).abs() < 1e-5, "t={} {} vs {}", m.t, v[1], want);
    }
}

#[test]
fn gaps_are_interpolated_or_held_within_the_limit_and_invalid_beyond() {
    let fast = sampled(100.0, 0.0, 8.0, lin_a);
    // Slow 10 Hz channel: a 0.6 s gap (1.0 -> 1.6) and a 2.5 s gap (3.0 -> 5.5).
    let slow: Vec<(f64, f32)> = sampled(10.0, 0.0, 8.0, lin_b)
        .into_iter()
        .filter(|&(t, _)| !(1.05..1.55).contains(&t) && !(3.05..5.45).contains(&t))
        .collect();
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 512).unwrap();
    let rows = run(&mut sync, &[fast, slow]);
    let held = lin_b(3.0) as f32;
    for (v, m) in rows.values.iter().zip(&rows.meta) {
        let t = m.t;
        if (t - 5.5).abs() < 1e-9 {
            // The fast channel's 5.50 sample comes first in merged order, so this row is
            // emitted while the slow channel is still silent (held, invalid).
            assert!(!m.valid && v[1] == held);
        } else if t <= 3.0 + 1e-9 || t > 5.5 {
            // Short gap bridged by interpolation (exact for a linear signal).
            assert!(m.valid, "t={t}");
            assert!((f64::from(v[1]) - lin_b(t)).abs() < 1e-4, "t={t}");
        } else {
            assert_eq!(v[1], held, "t={t}: long gap holds the last value");
            assert_eq!(m.valid, t - 3.0 <= 1.0 + 1e-9, "t={t}");
        }
        assert!((f64::from(v[0]) - lin_a(t)).abs() < 1e-4);
    }
    assert!(rows.meta.iter().any(|m| !m.valid));
    assert!((rows.meta.last().unwrap().t - 8.0).abs() < 1e-9);
}

#[test]
fn silent_channel_is_held_then_invalid_while_others_continue() {
    let fast = sampled(100.0, 0.0, 4.0, lin_a);
    let slow = sampled(10.0, 0.0, 1.0, lin_b);
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 512).unwrap();
    let rows = run(&mut sync, &[fast, slow]);
    // Rows up to 4.0 come out although the slow channel stopped at 1.0.
    assert!((rows.meta.last().unwrap().t - 4.0).abs() < 1e-9);
    for (v, m) in rows.values.iter().zip(&rows.meta) {
        if m.t > 1.0 + 1e-9 {
            assert_eq!(v[1], lin_b(1.0) as f32);
        }
        assert_eq!(m.valid, m.t <= 2.0 + 1e-9, "t={}", m.t);
    }
}

#[test]
fn bad_samples_are_counted_and_good_data_around_them_kept() {
    let fast = sampled(100.0, 0.0, 5.0, lin_a);
    let slow = sampled(6.5, 0.0, 5.0, lin_b);
    let mut clean_sync = ChannelSync::with_capacity(2, 100.0, 1.0, 256).unwrap();
    let clean = run(&mut clean_sync, &[fast.clone(), slow.clone()]);

    let mut dirty_fast = fast.clone();
    dirty_fast[100].1 = f32::NAN; // bad value
    dirty_fast.insert(200, (f64::INFINITY, 1.0)); // bad time (merged first, dropped)
    dirty_fast.insert(300, (1.0, 123.0)); // time going backwards
    dirty_fast.insert(400, (dirty_fast[399].0, 5.0)); // repeated time
    let mut dirty_slow = slow.clone();
    dirty_slow.insert(10, (dirty_slow[9].0 - 0.5, 0.0)); // backwards on the slow channel
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 256).unwrap();
    let dirty = run(&mut sync, &[dirty_fast, dirty_slow]);

    let d = sync.drops();
    assert_eq!(
        (
            d.non_finite,
            d.time_backwards,
            d.queue_full,
            d.unknown_channel
        ),
        (2, 3, 0, 0)
    );
    assert_eq!(sync.push(7, 1.0, 1.0), Err(SampleDrop::UnknownChannel));
    assert_eq!(sync.drops().total(), 6);
    assert_eq!(dirty.meta, clean.meta);
    for (a, b) in dirty.values.iter().zip(&clean.values) {
        // The NaN sample is bridged by interpolation of its linear neighbours.
        assert!((a[0] - b[0]).abs() < 1e-4 && a[1] == b[1]);
    }
}

#[test]
fn missing_channel_delays_rows_by_the_hold_limit_then_marks_them_invalid() {
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 512).unwrap();
    let mut row = [0.0f32; 2];
    for i in 0..=100 {
        sync.push(0, i as f64 * 0.01, i as f32).unwrap();
    }
    // Newest time 1.0 is not beyond the hold limit past the first sample: nothing yet.
    assert_eq!(sync.pop_row(&mut row), None);
    for i in 101..=300 {
        sync.push(0, i as f64 * 0.01, i as f32).unwrap();
    }
    let mut n = 0;
    while let Some(m) = sync.pop_row(&mut row) {
        assert!(!m.valid);
        assert_eq!((row[0], row[1]), (n as f32, 0.0));
        n += 1;
    }
    assert_eq!(n, 301, "rows 0.00..=3.00");
    // The channel appears: rows become valid from its first sample on.
    for i in 301..=400 {
        let t = i as f64 * 0.01;
        sync.push(0, t, i as f32).unwrap();
        if i % 10 == 5 {
            sync.push(1, t, -1.0).unwrap();
        }
    }
    let mut valid_rows = Vec::new();
    while let Some(m) = sync.pop_row(&mut row) {
        valid_rows.push((m.t, m.valid));
    }
    for (t, valid) in valid_rows {
        assert_eq!(valid, t >= 3.05 - 1e-9, "t={t}");
    }
    assert_eq!(sync.drops().total(), 0);
}

#[test]
fn full_queue_rejects_and_counts() {
    let mut sync = ChannelSync::with_capacity(2, 100.0, 10.0, 4).unwrap();
    for i in 0..4 {
        sync.push(0, f64::from(i), 0.0).unwrap();
    }
    assert_eq!(sync.push(0, 9.0, 0.0), Err(SampleDrop::QueueFull));
    assert_eq!(sync.drops().queue_full, 1);
    assert_eq!(sync.queued(0), 4);
}

#[test]
fn grid_is_aligned_to_the_base_period_on_absolute_time() {
    let t0 = 1_648_045_178.001_2;
    let a = sampled(400.0, t0, t0 + 2.0, |t| t - t0);
    let b = sampled(50.0, t0 + 0.013, t0 + 2.0, |t| t - t0);
    let mut sync = ChannelSync::with_capacity(2, 100.0, 1.0, 512).unwrap();
    let rows = run(&mut sync, &[a, b]);
    let first = rows.meta[0].t;
    assert!(first >= t0 + 0.013 - 1e-6 && first < t0 + 0.023 + 1e-6);
    assert!(((first * 100.0).round() - first * 100.0).abs() < 1e-3);
    for (v, m) in rows.values.iter().zip(&rows.meta) {
        assert!(m.valid);
        assert!((f64::from(v[0]) - (m.t - t0)).abs() < 1e-4 && (v[0] - v[1]).abs() < 1e-4);
    }
}
