//! What both embodiments share: the rigid-body state, the command, the waypoint controller
//! (pure pursuit on the mission legs, using ground-truth localisation like a survey-grade
//! GNSS/mocap-guided data-collection drive), a Gaussian helper and the terrain-dependent slip
//! process. Spot dynamics live in [`super::legged`], Husky dynamics in [`super::wheeled`].

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::noise;
use super::scenario::{Leg, Mission};
use super::terrain::Terrain;

/// Physics step (s): 400 Hz internal rate, sensors are decimated from it.
pub const PHYSICS_DT: f64 = 1.0 / 400.0;
pub const GRAVITY: f64 = 9.81;

/// Rigid-body state of the robot base in the world frame (ZYX Euler: yaw, pitch, roll;
/// ROS convention, pitch > 0 is nose down).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Body {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
    pub pitch: f64,
    pub roll: f64,
    /// Body-frame forward and lateral velocity (m/s), world vertical velocity (m/s).
    pub v: f64,
    pub vy: f64,
    pub vz: f64,
    /// Euler angle rates (rad/s).
    pub yaw_rate: f64,
    pub pitch_rate: f64,
    pub roll_rate: f64,
    /// Vertical acceleration (m/s^2) including vibration modes.
    pub az: f64,
    /// Forward acceleration along the body x axis (m/s^2).
    pub ax: f64,
}

impl Body {
    /// Angular velocity in the body frame from the ZYX Euler rates.
    pub fn omega_body(&self) -> [f64; 3] {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        [
            self.roll_rate - self.yaw_rate * sp,
            self.pitch_rate * cr + self.yaw_rate * sr * cp,
            -self.pitch_rate * sr + self.yaw_rate * cr * cp,
        ]
    }

    /// Body-to-world rotation matrix (row-major).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        rotation(self.roll, self.pitch, self.yaw)
    }

    /// Orientation quaternion (x, y, z, w).
    pub fn quaternion(&self) -> [f64; 4] {
        quaternion(self.roll, self.pitch, self.yaw)
    }
}

/// ZYX rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn rotation(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Quaternion (x, y, z, w) of ZYX Euler angles.
pub fn quaternion(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (0.5 * roll).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    let (sy, cy) = (0.5 * yaw).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// Velocity command (body frame), as published on `cmd_vel`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub v: f64,
    pub vy: f64,
    pub w: f64,
}

/// Standard normal sample (Box-Muller; deterministic given the generator state).
pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(1e-12..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// First-order low-pass step toward `target` with time constant `tau`.
#[inline]
pub fn lag(x: f64, target: f64, tau: f64, dt: f64) -> f64 {
    x + (target - x) * (dt / (tau + dt))
}

/// Slip ratio on `terrain` at world (x, y): the terrain's slip, modulated by a spatial noise
/// field (patchy ground) and by turning.
pub fn slip_ratio(terrain: &Terrain, seed: u32, x: f64, y: f64, turn: f64) -> f64 {
    let patchy = 1.0 + 0.35 * noise::value(seed ^ 0xD00D, x * 0.8, y * 0.8);
    (terrain.slip * patchy * (1.0 + 0.6 * turn.abs())).clamp(0.0, 0.6)
}

/// Pure-pursuit waypoint follower over the mission legs.
#[derive(Debug, Clone)]
pub struct Controller {
    legs: Vec<Leg>,
    leg: usize,
    wp: usize,
    entered: bool,
    pub v_nominal: f64,
    pub w_max: f64,
}

impl Controller {
    pub fn new(mission: &Mission, v_nominal: f64, w_max: f64) -> Self {
        Controller {
            legs: mission.legs.clone(),
            leg: 0,
            wp: 0,
            entered: false,
            v_nominal,
            w_max,
        }
    }

    /// Index of the current leg.
    pub fn leg(&self) -> usize {
        self.leg
    }

    /// Command at time `t` for the true pose (x, y, yaw).
    pub fn command(&mut self, t: f64, x: f64, y: f64, yaw: f64) -> Command {
        loop {
            let Some(leg) = self.legs.get(self.leg) else {
                return Command::default();
            };
            if leg.waypoints.is_empty() {
                self.leg += 1;
                continue;
            }
            if !self.entered {
                // Join a loop at its nearest waypoint; a transit starts at its first one.
                self.wp = if leg.looped {
                    let d = |p: &[f64; 2]| (p[0] - x).powi(2) + (p[1] - y).powi(2);
                    let mut best = 0;
                    for (i, p) in leg.waypoints.iter().enumerate() {
                        if d(p) < d(&leg.waypoints[best]) {
                            best = i;
                        }
                    }
                    best
                } else {
                    0
                };
                self.entered = true;
            }
            // Leave a loop early enough to reach the next transit's first waypoint by the
            // block's deadline, so late blocks are not eaten by the transits before them.
            let eta = match self.legs.get(self.leg + 1) {
                Some(next) if !next.looped && !next.waypoints.is_empty() => {
                    let a = next.waypoints[0];
                    ((a[0] - x).powi(2) + (a[1] - y).powi(2)).sqrt() / self.v_nominal.max(0.1)
                }
                _ => 0.0,
            };
            if leg.looped && t + eta >= leg.until_s && self.leg + 1 < self.legs.len() {
                self.leg += 1;
                self.entered = false;
                continue;
            }
            let p = leg.waypoints[self.wp];
            let dist = ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt();
            if dist < 0.8 {
                if self.wp + 1 < leg.waypoints.len() {
                    self.wp += 1;
                    continue;
                } else if leg.looped {
                    self.wp = 0;
                    continue;
                } else if self.leg + 1 < self.legs.len() {
                    self.leg += 1;
                    self.entered = false;
                    continue;
                }
                return Command::default();
            }
            let bearing = (p[1] - y).atan2(p[0] - x);
            let mut err = bearing - yaw;
            while err > std::f64::consts::PI {
                err -= std::f64::consts::TAU;
            }
            while err < -std::f64::consts::PI {
                err += std::f64::consts::TAU;
            }
            let w = (1.5 * err).clamp(-self.w_max, self.w_max);
            let v = self.v_nominal * (1.0 - err.abs() / 1.2).clamp(0.15, 1.0);
            return Command { v, vy: 0.0, w };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_matches_rotation() {
        let (r, p, y) = (0.1, -0.2, 1.3);
        let q = quaternion(r, p, y);
        let m = rotation(r, p, y);
        // R[2][1] = 2 (yz + wx)
        assert!((m[2][1] - 2.0 * (q[1] * q[2] + q[3] * q[0])).abs() < 1e-12);
        assert!((m[0][0] - (1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))).abs() < 1e-12);
    }
}
