//! Deterministic, seedable procedural noise: integer hashes, value noise and cell (Voronoi-like)
//! patterns. Pure functions of (seed, position), so the world needs no stored textures and the
//! result never depends on evaluation order.

/// 32-bit avalanche hash of a seed and two lattice coordinates.
#[inline]
pub fn hash3(seed: u32, x: i32, y: i32) -> u32 {
    let mut h = seed ^ 0x9E37_79B9;
    h = h.wrapping_add((x as u32).wrapping_mul(0x85EB_CA6B));
    h ^= h >> 15;
    h = h.wrapping_add((y as u32).wrapping_mul(0xC2B2_AE35));
    h ^= h >> 13;
    h = h.wrapping_mul(0x27D4_EB2F);
    h ^= h >> 16;
    h = h.wrapping_mul(0x1656_67B1);
    h ^ (h >> 15)
}

/// Hash to a float in [0, 1).
#[inline]
pub fn hash01(seed: u32, x: i32, y: i32) -> f64 {
    (hash3(seed, x, y) >> 8) as f64 * (1.0 / 16_777_216.0)
}

#[inline]
fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// Value noise in [-1, 1] on a unit lattice (smoothstep interpolation).
#[inline]
pub fn value(seed: u32, x: f64, y: f64) -> f64 {
    let xf = x.floor();
    let yf = y.floor();
    let (ix, iy) = (xf as i32, yf as i32);
    let (tx, ty) = (smooth(x - xf), smooth(y - yf));
    let a = hash01(seed, ix, iy);
    let b = hash01(seed, ix + 1, iy);
    let c = hash01(seed, ix, iy + 1);
    let d = hash01(seed, ix + 1, iy + 1);
    let ab = a + (b - a) * tx;
    let cd = c + (d - c) * tx;
    2.0 * (ab + (cd - ab) * ty) - 1.0
}

/// Fractal sum of `octaves` value-noise layers, each half the scale and amplitude; roughly
/// unit RMS-normalised. `scale` is the largest feature size (same unit as x, y).
pub fn fbm(seed: u32, x: f64, y: f64, scale: f64, octaves: u32) -> f64 {
    let mut sum = 0.0;
    let mut amp = 1.0;
    let mut norm = 0.0;
    let mut f = 1.0 / scale;
    for o in 0..octaves {
        sum += amp * value(seed.wrapping_add(o * 7919), x * f, y * f);
        norm += amp;
        amp *= 0.5;
        f *= 2.0;
    }
    sum / norm
}

/// Cell pattern on a jittered lattice of pitch `pitch`: returns (distance to the nearest cell
/// border normalised to [0, ~0.5], cell hash in [0, 1)). Used for cobblestones.
pub fn cells(seed: u32, x: f64, y: f64, pitch: f64) -> (f64, f64) {
    let px = x / pitch;
    let py = y / pitch;
    let (cx, cy) = (px.floor() as i32, py.floor() as i32);
    let mut d1 = f64::MAX;
    let mut d2 = f64::MAX;
    let mut id = 0.0;
    for j in -1..=1 {
        for i in -1..=1 {
            let gx = cx + i;
            let gy = cy + j;
            let fx = gx as f64 + 0.15 + 0.7 * hash01(seed, gx, gy);
            let fy = gy as f64 + 0.15 + 0.7 * hash01(seed ^ 0x5bd1_e995, gx, gy);
            let d = (fx - px).powi(2) + (fy - py).powi(2);
            if d < d1 {
                d2 = d1;
                d1 = d;
                id = hash01(seed ^ 0x1234_5678, gx, gy);
            } else if d < d2 {
                d2 = d;
            }
        }
    }
    (0.5 * (d2.sqrt() - d1.sqrt()), id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_bounded_and_deterministic() {
        for i in 0..1000 {
            let x = i as f64 * 0.137;
            let v = value(3, x, -x * 0.5);
            assert!((-1.0..=1.0).contains(&v));
            assert_eq!(v, value(3, x, -x * 0.5));
        }
        assert_ne!(value(3, 0.5, 0.5), value(4, 0.5, 0.5));
    }
}
