//! The paper's 11 terrains (Fig. 3, continual-learning order) with the physical parameters that
//! drive what the robot feels and the visual parameters of their procedural textures.
//!
//! Physical: rolling resistance coefficient and sinkage (drive torque / motor current and hence
//! energy), slip (commanded vs measured velocity), a surface roughness spectrum (RMS height and
//! correlation length, or a stone pitch for cobbles; drives vibration), lateral friction
//! (skid-steer turning resistance), vegetation height (swing-leg drag, canopy seen by sensors)
//! and hardness (touch-down impact stiffness). Visual: two colours, grain, contrast, pattern and
//! LiDAR reflectivity. Ids are the index into [`TERRAINS`], in the paper's order.

use super::noise;

/// Label value for rocks, walls and curb faces in label images and the terrain grid.
pub const OBSTACLE_ID: u8 = 254;
/// Label value for pixels that see no ground (sky).
pub const SKY_ID: u8 = 255;

/// Procedural texture family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    /// Fine random speckle (asphalt, gravel).
    Speckle,
    /// Low-frequency blotches (dirt).
    Blotch,
    /// Elongated blades (grass types).
    Blades,
    /// Wind ripples (sand).
    Ripples,
    /// Stones on a jittered lattice; `gap` = fraction of the pitch that is joint, shown in `alt`.
    Cells { pitch: f64, gap: f64 },
}

/// One terrain's physical and visual parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terrain {
    pub name: &'static str,
    pub rolling_resistance: f64,
    pub sinkage_m: f64,
    pub slip: f64,
    pub roughness_rms_m: f64,
    pub roughness_len_m: f64,
    pub lateral_friction: f64,
    pub vegetation_m: f64,
    pub hardness: f64,
    pub color: [f64; 3],
    pub alt_color: [f64; 3],
    pub grain_m: f64,
    pub contrast: f64,
    pub pattern: Pattern,
    pub reflectivity: f64,
}

const fn t(
    name: &'static str,
    phys: [f64; 8],
    color: [f64; 3],
    alt_color: [f64; 3],
    vis: [f64; 3],
    pattern: Pattern,
) -> Terrain {
    Terrain {
        name,
        rolling_resistance: phys[0],
        sinkage_m: phys[1],
        slip: phys[2],
        roughness_rms_m: phys[3],
        roughness_len_m: phys[4],
        lateral_friction: phys[5],
        vegetation_m: phys[6],
        hardness: phys[7],
        color,
        alt_color,
        grain_m: vis[0],
        contrast: vis[1],
        pattern,
        reflectivity: vis[2],
    }
}

/// The 11 terrains in the paper's continual order. Physical columns:
/// rolling resistance, sinkage (m), slip, roughness RMS (m), roughness length (m),
/// lateral friction, vegetation height (m), hardness.
pub const TERRAINS: [Terrain; 11] = [
    t(
        "asphalt",
        [0.015, 0.0, 0.01, 0.0015, 0.05, 0.80, 0.0, 1.0],
        [0.22, 0.22, 0.23],
        [0.30, 0.30, 0.31],
        [0.02, 0.15, 0.25],
        Pattern::Speckle,
    ),
    t(
        "cobblestone_grass",
        [0.055, 0.012, 0.04, 0.010, 0.20, 0.60, 0.05, 0.6],
        [0.46, 0.44, 0.40],
        [0.24, 0.40, 0.14],
        [0.05, 0.25, 0.35],
        Pattern::Cells {
            pitch: 0.20,
            gap: 0.20,
        },
    ),
    t(
        "grass",
        [0.085, 0.020, 0.06, 0.006, 0.25, 0.55, 0.08, 0.4],
        [0.20, 0.40, 0.12],
        [0.30, 0.50, 0.17],
        [0.05, 0.35, 0.45],
        Pattern::Blades,
    ),
    t(
        "coarse_gravel",
        [0.110, 0.030, 0.08, 0.016, 0.05, 0.60, 0.0, 0.8],
        [0.50, 0.47, 0.43],
        [0.32, 0.30, 0.28],
        [0.05, 0.45, 0.40],
        Pattern::Speckle,
    ),
    t(
        "bare_dirt",
        [0.035, 0.008, 0.03, 0.004, 0.30, 0.70, 0.0, 0.6],
        [0.45, 0.34, 0.22],
        [0.36, 0.27, 0.17],
        [0.30, 0.25, 0.30],
        Pattern::Blotch,
    ),
    t(
        "cobblestone",
        [0.028, 0.0, 0.02, 0.008, 0.15, 0.75, 0.0, 0.95],
        [0.50, 0.48, 0.46],
        [0.24, 0.23, 0.21],
        [0.05, 0.25, 0.35],
        Pattern::Cells {
            pitch: 0.15,
            gap: 0.08,
        },
    ),
    t(
        "tall_grass",
        [0.140, 0.035, 0.09, 0.007, 0.30, 0.50, 0.45, 0.3],
        [0.36, 0.45, 0.16],
        [0.52, 0.53, 0.26],
        [0.12, 0.40, 0.50],
        Pattern::Blades,
    ),
    t(
        "medium_grass",
        [0.110, 0.028, 0.075, 0.006, 0.30, 0.52, 0.22, 0.35],
        [0.26, 0.44, 0.14],
        [0.36, 0.50, 0.20],
        [0.08, 0.35, 0.48],
        Pattern::Blades,
    ),
    t(
        "spaced_cobblestone",
        [0.045, 0.010, 0.035, 0.013, 0.28, 0.65, 0.0, 0.7],
        [0.56, 0.53, 0.49],
        [0.40, 0.32, 0.22],
        [0.05, 0.25, 0.35],
        Pattern::Cells {
            pitch: 0.28,
            gap: 0.25,
        },
    ),
    t(
        "sand",
        [0.190, 0.060, 0.14, 0.004, 0.50, 0.45, 0.0, 0.15],
        [0.80, 0.72, 0.52],
        [0.72, 0.63, 0.44],
        [0.40, 0.12, 0.55],
        Pattern::Ripples,
    ),
    t(
        "fine_gravel",
        [0.060, 0.015, 0.045, 0.006, 0.02, 0.60, 0.0, 0.7],
        [0.62, 0.58, 0.52],
        [0.50, 0.47, 0.42],
        [0.015, 0.30, 0.45],
        Pattern::Speckle,
    ),
];

/// Terrain id by name (`asphalt`, ..., `fine_gravel`).
pub fn id_of(name: &str) -> Option<u8> {
    TERRAINS
        .iter()
        .position(|t| t.name == name)
        .map(|i| i as u8)
}

impl Terrain {
    /// Small-scale surface height (m) at world (x, y) on top of the macro heightfield: the
    /// roughness spectrum the wheels and feet ride over (the source of vibration).
    pub fn micro_height(&self, seed: u32, x: f64, y: f64) -> f64 {
        let rms = self.roughness_rms_m;
        match self.pattern {
            Pattern::Cells { pitch, gap } => {
                let (border, id) = noise::cells(seed, x, y, pitch);
                let g = 0.5 * gap;
                if border < g {
                    -rms
                } else {
                    let dome = ((border - g) / (0.5 - g).max(1e-3)).min(1.0).sqrt();
                    rms * (2.0 * dome - 1.0 + 0.4 * (id - 0.5))
                }
            }
            _ => 1.7 * rms * noise::fbm(seed, x, y, self.roughness_len_m, 3),
        }
    }

    /// Linear-RGB albedo at world (x, y); `footprint` is the pixel footprint (m), used to drop
    /// octaves finer than a pixel (anti-aliasing and speed).
    pub fn albedo(&self, seed: u32, x: f64, y: f64, footprint: f64) -> [f64; 3] {
        let g = self.grain_m;
        let fine = |s: f64| {
            if footprint < s {
                1.0
            } else {
                (s / footprint).max(0.0)
            }
        };
        let mix = |m: f64| {
            let m = m.clamp(0.0, 1.0);
            [
                self.color[0] + (self.alt_color[0] - self.color[0]) * m,
                self.color[1] + (self.alt_color[1] - self.color[1]) * m,
                self.color[2] + (self.alt_color[2] - self.color[2]) * m,
            ]
        };
        let blotch = 0.5 + 0.5 * noise::fbm(seed ^ 0xA5A5, x, y, 2.5, 2);
        let (m, shade) = match self.pattern {
            Pattern::Speckle => {
                let s = noise::value(seed, x / g, y / g) * fine(g);
                (
                    0.5 * blotch + 0.5 * (0.5 + 0.5 * s),
                    1.0 + self.contrast * s,
                )
            }
            Pattern::Blotch => {
                let s = noise::fbm(seed, x, y, g, 3);
                let f = noise::value(seed ^ 7, x / 0.03, y / 0.03) * fine(0.03);
                (0.5 + 0.5 * s, 1.0 + self.contrast * (0.5 * s + 0.3 * f))
            }
            Pattern::Blades => {
                // Blades: stretched noise along a slowly turning direction.
                let a = 2.0 * noise::value(seed ^ 11, x * 0.5, y * 0.5);
                let (c, s) = (a.cos(), a.sin());
                let u = (c * x + s * y) / (g * 0.25);
                let v = (-s * x + c * y) / (g * 2.0);
                let b = noise::value(seed, u, v) * fine(g * 0.25);
                (
                    0.6 * blotch + 0.4 * (0.5 + 0.5 * b),
                    1.0 + self.contrast * b,
                )
            }
            Pattern::Ripples => {
                let w = noise::value(seed ^ 3, x * 0.2, y * 0.2);
                let r = ((x + 0.6 * y) / g * std::f64::consts::TAU + 2.0 * w).sin() * fine(g * 0.3);
                let f = noise::value(seed ^ 9, x / 0.01, y / 0.01) * fine(0.01);
                (blotch, 1.0 + self.contrast * (0.6 * r + 0.4 * f))
            }
            Pattern::Cells { pitch, gap } => {
                let (border, id) = noise::cells(seed, x, y, pitch);
                let in_gap = border < 0.5 * gap;
                let f = noise::value(seed ^ 5, x / 0.02, y / 0.02) * fine(0.02);
                if in_gap && footprint < pitch {
                    (1.0, 1.0 + 0.2 * f)
                } else {
                    let tone = 1.0 + self.contrast * (id - 0.5) * 1.5 + 0.1 * f;
                    let m = if footprint < pitch {
                        0.1 * blotch
                    } else {
                        gap * 1.5
                    };
                    (m, tone)
                }
            }
        };
        let c = mix(m);
        [c[0] * shade, c[1] * shade, c[2] * shade]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_ordered_like_the_paper() {
        assert_eq!(TERRAINS.len(), 11);
        assert_eq!(id_of("asphalt"), Some(0));
        assert_eq!(id_of("fine_gravel"), Some(10));
        for (i, a) in TERRAINS.iter().enumerate() {
            assert!(TERRAINS[..i].iter().all(|b| b.name != a.name));
        }
    }

    #[test]
    fn micro_height_scales_with_roughness() {
        let rms = |t: &Terrain| {
            let mut s = 0.0;
            for i in 0..2000 {
                let h = t.micro_height(1, i as f64 * 0.013, 0.37 * i as f64 * 0.01);
                s += h * h;
            }
            (s / 2000.0).sqrt()
        };
        assert!(rms(&TERRAINS[3]) > 3.0 * rms(&TERRAINS[0]));
    }
}
