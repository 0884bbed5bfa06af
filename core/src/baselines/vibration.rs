//! VibrationSource baseline (paper, supplementary "score comparison" and Sec. V-D: "VibrationSource is
//! IMU z-axis PSD over 10.24 s", after "How does it feel?", Sathyamoorthy et al.; Sec. II:
//! "high vibrations along the robot's z-axis are considered directly proportional to terrain
//! difficulty").
//!
//! Keeps the last N rows of the profile's `vibration_channel` (N = `vibration_window_s *
//! base_rate_hz` rounded, 1024 at 100 Hz; any N works with realfft). Every `window.stride`
//! rows once N rows are in, it removes the mean, applies a periodic Hann window, takes the
//! one-sided periodogram
//! `PSD[k] = c_k |X_k|^2 / (fs * sum w^2)` (`c_k = 2` except DC and Nyquist) and returns the
//! band power `sum_{f_k in band} PSD[k] * fs / N` in (m/s^2)^2 as the cost. By Parseval the
//! full-band power equals the window's variance, so the cost is "vibration energy above
//! `band_lo_hz`" (default 1 Hz: above the slow attitude / load changes) and below
//! `band_hi_hz` (default Nyquist). The FFT is planned and all buffers allocated in `new`.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use crate::profile::Profile;
use crate::source::ScoreSource;
use crate::CoreError;

/// Frequency band of the vibration cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibrationBand {
    pub lo_hz: f64,
    /// Clamped to Nyquist.
    pub hi_hz: f64,
}

impl Default for VibrationBand {
    fn default() -> Self {
        Self {
            lo_hz: 1.0,
            hi_hz: f64::INFINITY,
        }
    }
}

/// PSD band power of one channel over a sliding window.
pub struct VibrationSource {
    channel: usize,
    stride: usize,
    fs: f64,
    ring: Vec<f32>,
    head: usize,
    filled: usize,
    rows_since: usize,
    hann: Vec<f32>,
    window_power: f64,
    band: (usize, usize),
    fft: Arc<dyn RealToComplex<f32>>,
    input: Vec<f32>,
    spectrum: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    psd: Vec<f32>,
}

impl VibrationSource {
    /// From the profile: `sources.vibration_channel`, `sources.vibration_window_s`,
    /// `window.stride`, `window.base_rate_hz`, default band.
    pub fn new(profile: &Profile) -> Result<Self, CoreError> {
        Self::with_band(profile, VibrationBand::default())
    }

    pub fn with_band(profile: &Profile, band: VibrationBand) -> Result<Self, CoreError> {
        let channel = profile.channel_index(&profile.sources.vibration_channel)?;
        let fs = profile.window.base_rate_hz;
        let n = (profile.sources.vibration_window_s * fs).round();
        if !(n.is_finite() && n >= 8.0) {
            return Err(CoreError::InvalidProfile {
                field: "sources.vibration_window_s",
                reason: "must cover at least 8 base-rate rows".into(),
            });
        }
        Self::with_params(channel, n as usize, profile.window.stride, fs, band)
    }

    /// Explicit shape: column `channel` of each row, `n` rows per PSD, a cost every `stride`
    /// rows, rows at `fs` Hz.
    pub fn with_params(
        channel: usize,
        n: usize,
        stride: usize,
        fs: f64,
        band: VibrationBand,
    ) -> Result<Self, CoreError> {
        let bad = |field, reason: &str| CoreError::InvalidProfile {
            field,
            reason: reason.into(),
        };
        if n < 8 || stride == 0 || !(fs.is_finite() && fs > 0.0) {
            return Err(bad(
                "sources.vibration_window_s",
                "need n >= 8, stride >= 1, fs > 0",
            ));
        }
        let df = fs / n as f64;
        let last_bin = n / 2;
        let lo = ((band.lo_hz.max(0.0) / df) - 1e-9).ceil() as usize;
        let hi = ((band.hi_hz / df) + 1e-9).floor().min(last_bin as f64) as usize;
        if band.lo_hz.partial_cmp(&band.hi_hz) != Some(std::cmp::Ordering::Less) || lo > hi {
            return Err(bad("vibration band", "empty frequency band"));
        }
        let hann: Vec<f32> = (0..n)
            .map(|i| (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()) as f32)
            .collect();
        let window_power = hann.iter().map(|&w| f64::from(w) * f64::from(w)).sum();
        let fft = RealFftPlanner::<f32>::new().plan_fft_forward(n);
        Ok(Self {
            channel,
            stride,
            fs,
            ring: vec![0.0; n],
            head: 0,
            filled: 0,
            rows_since: 0,
            hann,
            window_power,
            band: (lo, hi),
            input: fft.make_input_vec(),
            spectrum: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            psd: vec![0.0; last_bin + 1],
            fft,
        })
    }

    /// Rows per PSD (N).
    pub fn window_len(&self) -> usize {
        self.ring.len()
    }

    /// Frequency resolution `fs / N`, Hz.
    pub fn bin_hz(&self) -> f64 {
        self.fs / self.ring.len() as f64
    }

    /// Inclusive bin range of the band.
    pub fn band_bins(&self) -> (usize, usize) {
        self.band
    }

    /// One-sided PSD of the last computed window, (unit^2)/Hz per bin `k * bin_hz()`.
    pub fn psd(&self) -> &[f32] {
        &self.psd
    }

    /// Computes the PSD of the current window and returns its band power.
    fn band_power(&mut self) -> f32 {
        let n = self.ring.len();
        let oldest = if self.filled == n { self.head } else { 0 };
        let mean = self.ring.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        for (i, (slot, &w)) in self.input.iter_mut().zip(&self.hann).enumerate() {
            let x = f64::from(self.ring[(oldest + i) % n]) - mean;
            *slot = (x * f64::from(w)) as f32;
        }
        if self
            .fft
            .process_with_scratch(&mut self.input, &mut self.spectrum, &mut self.scratch)
            .is_err()
        {
            return f32::NAN;
        }
        let norm = 1.0 / (self.fs * self.window_power);
        let nyquist = if n.is_multiple_of(2) {
            n / 2
        } else {
            usize::MAX
        };
        let mut power = 0.0f64;
        for (k, (p, x)) in self.psd.iter_mut().zip(&self.spectrum).enumerate() {
            let two_sided = if k == 0 || k == nyquist { 1.0 } else { 2.0 };
            let v = two_sided * f64::from(x.norm_sqr()) * norm;
            *p = v as f32;
            if (self.band.0..=self.band.1).contains(&k) {
                power += v;
            }
        }
        (power * self.bin_hz()) as f32
    }
}

impl ScoreSource for VibrationSource {
    fn name(&self) -> &'static str {
        "vibration"
    }

    fn reset(&mut self) {
        self.head = 0;
        self.filled = 0;
        self.rows_since = 0;
    }

    fn push_row(&mut self, _t: f64, row: &[f32]) -> Option<f32> {
        let n = self.ring.len();
        self.ring[self.head] = row[self.channel];
        self.head = (self.head + 1) % n;
        self.filled = (self.filled + 1).min(n);
        self.rows_since += 1;
        if self.filled < n || self.rows_since < self.stride {
            return None;
        }
        self.rows_since = 0;
        let cost = self.band_power();
        cost.is_finite().then_some(cost)
    }
}

#[cfg(test)]
mod tests {
    use super::{VibrationBand, VibrationSource};
    use crate::source::ScoreSource;

    fn run(v: &mut VibrationSource, f: impl Fn(f64) -> f64, rows: usize) -> Vec<f32> {
        (0..rows)
            .filter_map(|i| {
                let t = i as f64 / 100.0;
                v.push_row(t, &[0.0, f(t) as f32])
            })
            .collect()
    }

    #[test]
    fn sine_peaks_at_its_frequency_and_power_is_its_variance() {
        let full = VibrationBand {
            lo_hz: 0.0,
            hi_hz: f64::INFINITY,
        };
        for (freq, amp, tol) in [(12.5, 0.8, 1e-4), (7.3, 2.0, 1e-2), (31.0, 0.3, 1e-2)] {
            let mut v = VibrationSource::with_params(1, 1024, 50, 100.0, full).unwrap();
            let sine = |t: f64| 9.81 + amp * (2.0 * std::f64::consts::PI * freq * t).sin();
            let costs = run(&mut v, sine, 1024 + 200);
            assert_eq!(
                costs.len(),
                1 + 200 / 50,
                "first cost when full, then every stride"
            );
            let peak = (0..v.psd().len())
                .max_by(|&a, &b| v.psd()[a].total_cmp(&v.psd()[b]))
                .unwrap();
            assert!(
                (peak as f64 * v.bin_hz() - freq).abs() <= v.bin_hz() / 2.0 + 1e-9,
                "{freq}: peak bin {peak}"
            );
            // Parseval: the full-band power of a sine is amp^2 / 2 (DC offset removed).
            let want = amp * amp / 2.0;
            for c in costs {
                assert!(
                    (f64::from(c) - want).abs() < tol * want,
                    "{freq} Hz: {c} vs {want}"
                );
            }
        }
    }

    #[test]
    fn band_excludes_low_frequencies_and_profile_sizing() {
        let band = VibrationBand {
            lo_hz: 1.0,
            hi_hz: f64::INFINITY,
        };
        let mut v = VibrationSource::with_params(1, 1000, 10, 100.0, band).unwrap();
        assert_eq!(v.band_bins(), (10, 500));
        let slow = |t: f64| {
            (2.0 * std::f64::consts::PI * 0.3 * t).sin()
                + 0.1 * (2.0 * std::f64::consts::PI * 20.0 * t).sin()
        };
        let costs = run(&mut v, slow, 1000);
        // Only the 20 Hz part (power 0.005) counts; the 0.3 Hz swell (0.5) is outside the band.
        assert!((f64::from(costs[0]) - 0.005).abs() < 5e-4, "{}", costs[0]);
        assert!(VibrationSource::with_params(
            1,
            1000,
            10,
            100.0,
            VibrationBand {
                lo_hz: 60.0,
                hi_hz: 70.0
            }
        )
        .is_err());
    }
}
