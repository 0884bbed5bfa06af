//! The two GEMM shapes every convolution of the score VAE reduces to (paper, "Technical
//! Approach": the encoder's Conv1d layers, forward and backward).
//!
//! * [`gemm_nn`]: `C[m x n] (+)= A[m x k] * B[k x n]`, `A` with unit column stride and any
//!   row stride (an im2col view: row `t` of a row-major `time x channel` signal is
//!   `x[t*c .. t*c + k]`, row stride `c`), `B` contiguous.
//! * [`gemm_tn`]: `C[k x n] += A^T * D`, `A[t x k]` a strided view as above, `D[t x n]`
//!   contiguous: the weight gradient `dW = im2col(x)^T * dY`.
//!
//! Why our own kernel and not the `gemm` / `matrixmultiply` crates: both allocate packing
//! buffers inside every call, and the trainer step must not allocate. Ours needs no packing:
//! `B`/`D` rows are contiguous and `A` elements are broadcast, so a register tile of
//! 6 rows x 64 columns (24 AVX-512 accumulators) streams straight from the views, with a
//! k- (resp. t-) block small enough to keep the `B` (resp. `D`) block in L1. CPUs with AVX2
//! and FMA but no AVX-512 get the same kernel on a 6 x 16 tile (12 `ymm` accumulators); the
//! rest a portable loop nest. The two kernels are bit-identical (each element is the same
//! chain of FMAs over the same k-blocks); the portable path computes the same sums with a
//! separate multiply and add, so it differs by rounding. The choice is made per call from
//! `is_x86_feature_detected` (cached by std).
//! Measured against both crates in `benches/vae_step.rs` (see BENCHMARKS.md).

/// Rows of the register tile.
const MR: usize = 6;
/// Depth block of `gemm_nn` (`KC x 64` floats of `B` = 32 KiB, one L1).
const KC: usize = 128;
/// Time block of `gemm_tn` (`TB x 64` floats of `D`).
const TB: usize = 96;

/// `C[m x n] = (accumulate ? C : 0) + A * B`; `A[i][p] = a[i*lda + p]`, `B[p][j] = b[p*n + j]`,
/// `C[i][j] = c[i*ldc + j]`.
#[allow(clippy::too_many_arguments)]
pub fn gemm_nn(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    c: &mut [f32],
    ldc: usize,
    accumulate: bool,
) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(lda >= 1 && ldc >= n, "gemm_nn strides");
    assert!(a.len() >= (m - 1) * lda + k, "gemm_nn lhs too short");
    assert!(b.len() >= k * n, "gemm_nn rhs too short");
    assert!(c.len() >= (m - 1) * ldc + n, "gemm_nn dst too short");
    #[cfg(target_arch = "x86_64")]
    if n.is_multiple_of(16) && avx512::available() {
        // SAFETY: bounds asserted above; AVX-512F detected at run time.
        unsafe {
            avx512::nn(
                m,
                n,
                k,
                a.as_ptr(),
                lda,
                b.as_ptr(),
                c.as_mut_ptr(),
                ldc,
                accumulate,
            )
        };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if n.is_multiple_of(8) && avx2::available() {
        // SAFETY: bounds asserted above; AVX2 and FMA detected at run time.
        unsafe {
            avx2::nn(
                m,
                n,
                k,
                a.as_ptr(),
                lda,
                b.as_ptr(),
                c.as_mut_ptr(),
                ldc,
                accumulate,
            )
        };
        return;
    }
    portable::nn(m, n, k, a, lda, b, c, ldc, accumulate);
}

/// `C[k x n] += A^T * D`; `A[t][p] = a[t*lda + p]`, `D[t][j] = d[t*ldd + j]`,
/// `C[p][j] = c[p*ldc + j]`.
#[allow(clippy::too_many_arguments)]
pub fn gemm_tn(
    t: usize,
    k: usize,
    n: usize,
    a: &[f32],
    lda: usize,
    d: &[f32],
    ldd: usize,
    c: &mut [f32],
    ldc: usize,
) {
    if t == 0 || k == 0 || n == 0 {
        return;
    }
    assert!(lda >= 1 && ldd >= n && ldc >= n, "gemm_tn strides");
    assert!(a.len() >= (t - 1) * lda + k, "gemm_tn lhs too short");
    assert!(d.len() >= (t - 1) * ldd + n, "gemm_tn rhs too short");
    assert!(c.len() >= (k - 1) * ldc + n, "gemm_tn dst too short");
    #[cfg(target_arch = "x86_64")]
    if n.is_multiple_of(16) && avx512::available() {
        // SAFETY: bounds asserted above; AVX-512F detected at run time.
        unsafe {
            avx512::tn(
                t,
                k,
                n,
                a.as_ptr(),
                lda,
                d.as_ptr(),
                ldd,
                c.as_mut_ptr(),
                ldc,
            )
        };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if n.is_multiple_of(8) && avx2::available() {
        // SAFETY: bounds asserted above; AVX2 and FMA detected at run time.
        unsafe {
            avx2::tn(
                t,
                k,
                n,
                a.as_ptr(),
                lda,
                d.as_ptr(),
                ldd,
                c.as_mut_ptr(),
                ldc,
            )
        };
        return;
    }
    portable::tn(t, k, n, a, lda, d, ldd, c, ldc);
}

/// Force the portable path (tests compare both).
#[doc(hidden)]
pub mod portable {
    use super::{KC, TB};

    #[allow(clippy::too_many_arguments)]
    pub fn nn(
        m: usize,
        n: usize,
        k: usize,
        a: &[f32],
        lda: usize,
        b: &[f32],
        c: &mut [f32],
        ldc: usize,
        accumulate: bool,
    ) {
        if !accumulate {
            for i in 0..m {
                c[i * ldc..i * ldc + n].fill(0.0);
            }
        }
        for k0 in (0..k).step_by(KC) {
            let k1 = (k0 + KC).min(k);
            for i in 0..m {
                let crow = &mut c[i * ldc..i * ldc + n];
                for p in k0..k1 {
                    let av = a[i * lda + p];
                    let brow = &b[p * n..p * n + n];
                    for (cv, bv) in crow.iter_mut().zip(brow) {
                        *cv += av * bv;
                    }
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn tn(
        t: usize,
        k: usize,
        n: usize,
        a: &[f32],
        lda: usize,
        d: &[f32],
        ldd: usize,
        c: &mut [f32],
        ldc: usize,
    ) {
        for t0 in (0..t).step_by(TB) {
            let t1 = (t0 + TB).min(t);
            for p in 0..k {
                let crow = &mut c[p * ldc..p * ldc + n];
                for tt in t0..t1 {
                    let av = a[tt * lda + p];
                    let drow = &d[tt * ldd..tt * ldd + n];
                    for (cv, dv) in crow.iter_mut().zip(drow) {
                        *cv += av * dv;
                    }
                }
            }
        }
    }
}

/// The register-tile kernels of one x86 SIMD level: `$lanes`-float vectors, tiles of up to
/// `MR` rows x `$cols` columns (`$cols / $lanes` vectors per row).
#[cfg(target_arch = "x86_64")]
macro_rules! simd_kernels {
    ($name:ident, $feat:literal, $lanes:literal, $cols:literal, $available:expr,
     $zero:ident, $load:ident, $store:ident, $set1:ident, $fma:ident) => {
        mod $name {
            use super::{KC, MR, TB};
            use core::arch::x86_64::*;

            pub fn available() -> bool {
                $available
            }

            /// One `R x (LANES*NB)` tile of `C += A[R x kc] * B[kc x LANES*NB]`.
            #[target_feature(enable = $feat)]
            #[inline]
            #[allow(clippy::too_many_arguments)]
            unsafe fn nn_tile<const R: usize, const NB: usize>(
                kc: usize,
                a: *const f32,
                lda: usize,
                b: *const f32,
                ldb: usize,
                c: *mut f32,
                ldc: usize,
                load_c: bool,
            ) {
                // SAFETY (whole fn): the caller guarantees R rows of A (kc each), kc rows of
                // B and R rows of C (LANES*NB each) are in bounds.
                unsafe {
                    let mut acc = [[$zero(); NB]; R];
                    if load_c {
                        for (r, row) in acc.iter_mut().enumerate() {
                            for (q, v) in row.iter_mut().enumerate() {
                                *v = $load(c.add(r * ldc + $lanes * q));
                            }
                        }
                    }
                    for p in 0..kc {
                        let mut bv = [$zero(); NB];
                        for (q, v) in bv.iter_mut().enumerate() {
                            *v = $load(b.add(p * ldb + $lanes * q));
                        }
                        for (r, row) in acc.iter_mut().enumerate() {
                            let av = $set1(*a.add(r * lda + p));
                            for (q, v) in row.iter_mut().enumerate() {
                                *v = $fma(av, bv[q], *v);
                            }
                        }
                    }
                    for (r, row) in acc.iter().enumerate() {
                        for (q, v) in row.iter().enumerate() {
                            $store(c.add(r * ldc + $lanes * q), *v);
                        }
                    }
                }
            }

            /// One `R x (LANES*NB)` tile of `C[R x LANES*NB] += sum_t A[t, 0..R]^T D[t, ..]`.
            #[target_feature(enable = $feat)]
            #[inline]
            #[allow(clippy::too_many_arguments)]
            unsafe fn tn_tile<const R: usize, const NB: usize>(
                tb: usize,
                a: *const f32,
                lda: usize,
                d: *const f32,
                ldd: usize,
                c: *mut f32,
                ldc: usize,
            ) {
                // SAFETY (whole fn): the caller guarantees tb rows of A (R each), of D
                // (LANES*NB each) and R rows of C are in bounds.
                unsafe {
                    let mut acc = [[$zero(); NB]; R];
                    for (r, row) in acc.iter_mut().enumerate() {
                        for (q, v) in row.iter_mut().enumerate() {
                            *v = $load(c.add(r * ldc + $lanes * q));
                        }
                    }
                    for tt in 0..tb {
                        let mut dv = [$zero(); NB];
                        for (q, v) in dv.iter_mut().enumerate() {
                            *v = $load(d.add(tt * ldd + $lanes * q));
                        }
                        for (r, row) in acc.iter_mut().enumerate() {
                            let av = $set1(*a.add(tt * lda + r));
                            for (q, v) in row.iter_mut().enumerate() {
                                *v = $fma(av, dv[q], *v);
                            }
                        }
                    }
                    for (r, row) in acc.iter().enumerate() {
                        for (q, v) in row.iter().enumerate() {
                            $store(c.add(r * ldc + $lanes * q), *v);
                        }
                    }
                }
            }

            #[target_feature(enable = $feat)]
            #[allow(clippy::too_many_arguments)]
            pub unsafe fn nn(
                m: usize,
                n: usize,
                k: usize,
                a: *const f32,
                lda: usize,
                b: *const f32,
                c: *mut f32,
                ldc: usize,
                accumulate: bool,
            ) {
                // SAFETY: the public wrapper asserted every extent used here.
                unsafe {
                    if k == 0 && !accumulate {
                        for i in 0..m {
                            core::ptr::write_bytes(c.add(i * ldc), 0, n);
                        }
                        return;
                    }
                    for k0 in (0..k).step_by(KC) {
                        let kc = KC.min(k - k0);
                        let load_c = accumulate || k0 > 0;
                        for j0 in (0..n).step_by($cols) {
                            let nb = (n - j0).min($cols) / $lanes;
                            let bp = b.add(k0 * n + j0);
                            for i0 in (0..m).step_by(MR) {
                                let rows = MR.min(m - i0);
                                let ap = a.add(i0 * lda + k0);
                                let cp = c.add(i0 * ldc + j0);
                                dispatch!(nn_tile, rows, nb, (kc, ap, lda, bp, n, cp, ldc, load_c));
                            }
                        }
                    }
                }
            }

            #[target_feature(enable = $feat)]
            #[allow(clippy::too_many_arguments)]
            pub unsafe fn tn(
                t: usize,
                k: usize,
                n: usize,
                a: *const f32,
                lda: usize,
                d: *const f32,
                ldd: usize,
                c: *mut f32,
                ldc: usize,
            ) {
                // SAFETY: the public wrapper asserted every extent used here.
                unsafe {
                    for t0 in (0..t).step_by(TB) {
                        let tb = TB.min(t - t0);
                        for j0 in (0..n).step_by($cols) {
                            let nb = (n - j0).min($cols) / $lanes;
                            let dp = d.add(t0 * ldd + j0);
                            for r0 in (0..k).step_by(MR) {
                                let rows = MR.min(k - r0);
                                let ap = a.add(t0 * lda + r0);
                                let cp = c.add(r0 * ldc + j0);
                                dispatch!(tn_tile, rows, nb, (tb, ap, lda, dp, ldd, cp, ldc));
                            }
                        }
                    }
                }
            }
        }
    };
}

/// Tile kernel by (rows, vectors per row): up to 6 x 4.
#[cfg(target_arch = "x86_64")]
macro_rules! dispatch {
    ($f:ident, $rows:expr, $nb:expr, ($($arg:expr),*)) => {
        match ($rows, $nb) {
            (6, 4) => $f::<6, 4>($($arg),*), (5, 4) => $f::<5, 4>($($arg),*),
            (4, 4) => $f::<4, 4>($($arg),*), (3, 4) => $f::<3, 4>($($arg),*),
            (2, 4) => $f::<2, 4>($($arg),*), (1, 4) => $f::<1, 4>($($arg),*),
            (6, 3) => $f::<6, 3>($($arg),*), (5, 3) => $f::<5, 3>($($arg),*),
            (4, 3) => $f::<4, 3>($($arg),*), (3, 3) => $f::<3, 3>($($arg),*),
            (2, 3) => $f::<2, 3>($($arg),*), (1, 3) => $f::<1, 3>($($arg),*),
            (6, 2) => $f::<6, 2>($($arg),*), (5, 2) => $f::<5, 2>($($arg),*),
            (4, 2) => $f::<4, 2>($($arg),*), (3, 2) => $f::<3, 2>($($arg),*),
            (2, 2) => $f::<2, 2>($($arg),*), (1, 2) => $f::<1, 2>($($arg),*),
            (6, _) => $f::<6, 1>($($arg),*), (5, _) => $f::<5, 1>($($arg),*),
            (4, _) => $f::<4, 1>($($arg),*), (3, _) => $f::<3, 1>($($arg),*),
            (2, _) => $f::<2, 1>($($arg),*), _ => $f::<1, 1>($($arg),*),
        }
    };
}

// AVX-512: 6 x 64 tiles, 24 `zmm` accumulators.
#[cfg(target_arch = "x86_64")]
simd_kernels!(
    avx512,
    "avx512f",
    16,
    64,
    std::arch::is_x86_feature_detected!("avx512f"),
    _mm512_setzero_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_set1_ps,
    _mm512_fmadd_ps
);

// AVX2 + FMA without AVX-512 (16 `ymm` registers): 6 x 16 tiles, 12 accumulators.
#[cfg(target_arch = "x86_64")]
simd_kernels!(
    avx2,
    "avx2,fma",
    8,
    16,
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
    _mm256_setzero_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_set1_ps,
    _mm256_fmadd_ps
);

#[cfg(test)]
mod tests {
    use super::*;

    fn data(len: usize, seed: u32) -> Vec<f32> {
        (0..len)
            .map(|i| (((i as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 500.0 - 1.0)
            .collect()
    }

    #[test]
    fn vae_gemm_nn_matches_f64_reference() {
        for &(m, n, k, lda) in &[
            (13, 64, 300, 310),
            (7, 48, 5, 9),
            (990, 64, 363, 33),
            (1, 16, 1, 1),
            (5, 24, 17, 17),
        ] {
            let a = data((m - 1) * lda + k, 1);
            let b = data(k * n, 2);
            for acc in [false, true] {
                let c0 = data(m * n, 3);
                let mut c = c0.clone();
                gemm_nn(m, n, k, &a, lda, &b, &mut c, n, acc);
                let mut cp = c0.clone();
                portable::nn(m, n, k, &a, lda, &b, &mut cp, n, acc);
                for i in 0..m {
                    for j in 0..n {
                        let mut s = if acc { c0[i * n + j] as f64 } else { 0.0 };
                        for p in 0..k {
                            s += a[i * lda + p] as f64 * b[p * n + j] as f64;
                        }
                        let tol = 1e-4 * (k as f64).sqrt().max(1.0);
                        assert!(
                            (c[i * n + j] as f64 - s).abs() < tol,
                            "nn {m}x{n}x{k} ({i},{j})"
                        );
                        assert!((cp[i * n + j] as f64 - s).abs() < tol, "portable nn");
                    }
                }
            }
        }
    }

    #[test]
    fn vae_gemm_tn_matches_f64_reference() {
        for &(t, k, n, lda) in &[
            (200, 19, 64, 33),
            (984, 448, 64, 64),
            (3, 7, 32, 7),
            (1, 1, 16, 1),
            (9, 6, 40, 6),
        ] {
            let a = data((t - 1) * lda + k, 4);
            let d = data(t * n, 5);
            let c0 = data(k * n, 6);
            let mut c = c0.clone();
            gemm_tn(t, k, n, &a, lda, &d, n, &mut c, n);
            let mut cp = c0.clone();
            portable::tn(t, k, n, &a, lda, &d, n, &mut cp, n);
            for p in 0..k {
                for j in 0..n {
                    let mut s = c0[p * n + j] as f64;
                    for tt in 0..t {
                        s += a[tt * lda + p] as f64 * d[tt * n + j] as f64;
                    }
                    let tol = 1e-4 * (t as f64).sqrt().max(1.0);
                    assert!(
                        (c[p * n + j] as f64 - s).abs() < tol,
                        "tn {t}x{k}x{n} ({p},{j})"
                    );
                    assert!((cp[p * n + j] as f64 - s).abs() < tol, "portable tn");
                }
            }
        }
    }
}
