//! Spot-like legged robot: 4 legs x (hip_x, hip_y, knee), trotting gait, quasi-static joint
//! torques from the ground reaction forces.
//!
//! How terrain reaches the sensors (no label is ever copied into a channel):
//! * rolling resistance and sinkage -> horizontal ground reaction each stance foot must push
//!   against -> hip/knee torque (`tau = -J^T F`) and motor power;
//! * sinkage -> stance feet sink below the surface -> joint angles and foot heights change;
//! * vegetation -> swing legs push through it (drag torque) and lift higher (clearance);
//! * roughness spectrum -> landing height differences -> touch-down impacts excite a body
//!   vibration mode whose stiffness follows the terrain hardness -> IMU z acceleration;
//! * slip -> stance feet slide back, the body moves slower than the commanded speed.

use rand_chacha::ChaCha8Rng;

use super::robot::{gauss, lag, slip_ratio, Body, Command, GRAVITY, PHYSICS_DT};
use super::world::World;

pub const MASS: f64 = 32.7;
pub const L1: f64 = 0.32;
pub const L2: f64 = 0.34;
pub const STAND: f64 = 0.52;
pub const GAIT_HZ: f64 = 1.8;
pub const DUTY: f64 = 0.55;
/// Hip positions in the body frame: FL, FR, HL, HR.
pub const HIPS: [[f64; 2]; 4] = [[0.29, 0.11], [0.29, -0.11], [-0.29, 0.11], [-0.29, -0.11]];
const PHASE: [f64; 4] = [0.0, 0.5, 0.5, 0.0];
/// Joint names in the published order.
pub const JOINTS: [&str; 12] = [
    "front_left_hip_x",
    "front_left_hip_y",
    "front_left_knee",
    "front_right_hip_x",
    "front_right_hip_y",
    "front_right_knee",
    "rear_left_hip_x",
    "rear_left_hip_y",
    "rear_left_knee",
    "rear_right_hip_x",
    "rear_right_hip_y",
    "rear_right_knee",
];
pub const FEET: [&str; 4] = ["fl", "fr", "hl", "hr"];
/// The 16 per-foot quantities of Spot's foot state, in the published order.
pub const FOOT_FIELDS: [&str; 16] = [
    "px", "py", "pz", "contact", "slip_dx", "slip_dy", "slip_dz", "slip_vx", "slip_vy", "slip_vz",
    "normal_x", "normal_y", "normal_z", "mu", "pen_mean", "pen_std",
];

/// Per-foot state (Spot's `FootState`, physically derived).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootState {
    /// Foot position in `base_link` (m).
    pub pos: [f64; 3],
    /// Slip displacement since touch-down (m) and slip velocity (m/s), body axes.
    pub slip_d: [f64; 3],
    pub slip_v: [f64; 3],
    /// Ground normal under the foot in body axes.
    pub normal: [f64; 3],
    /// Friction use |F_t| / F_n of the last stance.
    pub mu: f64,
    /// Foot depth below the visible surface (sinkage + vegetation): mean and std over stance.
    pub pen_mean: f64,
    pub pen_std: f64,
    pen_n: f64,
    pen_s: f64,
    pen_ss: f64,
}

impl FootState {
    /// The 16 values in [`FOOT_FIELDS`] order (`contact` from the caller).
    pub fn values(&self, contact: bool) -> [f64; 16] {
        let c = if contact { 1.0 } else { 0.0 };
        [
            self.pos[0],
            self.pos[1],
            self.pos[2],
            c,
            self.slip_d[0],
            self.slip_d[1],
            self.slip_d[2],
            self.slip_v[0],
            self.slip_v[1],
            self.slip_v[2],
            self.normal[0],
            self.normal[1],
            self.normal[2],
            self.mu,
            self.pen_mean,
            self.pen_std,
        ]
    }
}

/// Spot state and its latest joint/foot quantities.
#[derive(Debug, Clone)]
pub struct Spot {
    pub body: Body,
    phase: f64,
    pub q: [f64; 12],
    pub qd: [f64; 12],
    pub tau: [f64; 12],
    pub contact: [bool; 4],
    pub foot_force: [f64; 4],
    pub foot_slip: [f64; 4],
    pub feet: [FootState; 4],
    /// Instantaneous motor power (W).
    pub power_w: f64,
    zb: f64,
    vzb: f64,
    yv: f64,
    vyv: f64,
    last_land: [f64; 4],
    first: bool,
    pub t: f64,
}

fn ik(x: f64, z: f64) -> (f64, f64) {
    let d2 = (x * x + z * z).min((L1 + L2 - 1e-3).powi(2));
    let c = ((d2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)).clamp(-1.0, 1.0);
    let q2 = -c.acos();
    let q1 = x.atan2(-z) - (L2 * q2.sin()).atan2(L1 + L2 * q2.cos());
    (q1, q2)
}

impl Spot {
    pub fn new(x: f64, y: f64, yaw: f64, world: &World) -> Self {
        let z = world.solid_height(x, y) + STAND;
        Spot {
            body: Body {
                x,
                y,
                z,
                yaw,
                ..Body::default()
            },
            phase: 0.0,
            q: [0.0; 12],
            qd: [0.0; 12],
            tau: [0.0; 12],
            contact: [true; 4],
            foot_force: [0.0; 4],
            foot_slip: [0.0; 4],
            feet: [FootState::default(); 4],
            power_w: 0.0,
            zb: z,
            vzb: 0.0,
            yv: 0.0,
            vyv: 0.0,
            last_land: [0.0; 4],
            first: true,
            t: 0.0,
        }
    }

    /// Advance one physics step under command `cmd`.
    pub fn step(&mut self, cmd: Command, world: &World, rng: &mut ChaCha8Rng) {
        let dt = PHYSICS_DT;
        self.t += dt;
        let b = self.body;
        let terr = world.physics_terrain(b.x, b.y);
        let s = slip_ratio(terr, world.tex_seed, b.x, b.y, cmd.w);
        // Body planar motion: slip makes the body slower than the legs' stroke.
        let v_prev = b.v;
        let mut nb = b;
        nb.v = lag(b.v, cmd.v * (1.0 - s), 0.25, dt);
        nb.yaw_rate = lag(b.yaw_rate, cmd.w * (1.0 - 0.5 * s), 0.2, dt);
        nb.vy = 0.03 * (std::f64::consts::TAU * GAIT_HZ * self.t).sin() * (b.v.abs() + 0.2);
        nb.ax = (nb.v - v_prev) / dt;
        nb.yaw += nb.yaw_rate * dt;
        let (sy, cy) = nb.yaw.sin_cos();
        nb.x += (nb.v * cy - nb.vy * sy) * dt;
        nb.y += (nb.v * sy + nb.vy * cy) * dt;
        // Attitude: follow the terrain plane under the hips halfway, plus gait sway.
        let hip_world = |h: [f64; 2]| [nb.x + h[0] * cy - h[1] * sy, nb.y + h[0] * sy + h[1] * cy];
        let hh = HIPS.map(|h| {
            let p = hip_world(h);
            world.solid_height(p[0], p[1])
        });
        let pitch_t = 0.5 * ((hh[2] + hh[3]) - (hh[0] + hh[1])).atan2(2.0 * 0.58);
        let roll_t = 0.5 * ((hh[0] + hh[2]) - (hh[1] + hh[3])).atan2(2.0 * 0.22);
        let tau_g = std::f64::consts::TAU * GAIT_HZ * self.t;
        let pitch = lag(b.pitch, pitch_t + 0.006 * (2.0 * tau_g).sin(), 0.12, dt);
        let roll = lag(b.roll, roll_t + 0.012 * tau_g.sin(), 0.12, dt);
        nb.pitch_rate = (pitch - b.pitch) / dt;
        nb.roll_rate = (roll - b.roll) / dt;
        nb.pitch = pitch;
        nb.roll = roll;

        // Gait.
        self.phase = (self.phase + GAIT_HZ * dt) % 1.0;
        let clearance = 0.08 + 0.35 * terr.vegetation_m;
        let mut stance_z = 0.0;
        let mut n_stance = 0usize;
        let mut feet = [[0.0f64; 4]; 4]; // x_rel, z_world, stance progress or -swing, swing speed
        for i in 0..4 {
            let ph = (self.phase + PHASE[i]) % 1.0;
            let v_side = nb.v + nb.yaw_rate * HIPS[i][1];
            let stroke = v_side / (1.0 - s);
            let len = stroke * DUTY / GAIT_HZ;
            let stance = ph < DUTY;
            let (xr, prog) = if stance {
                let p = ph / DUTY;
                (0.5 * len - len * p, p)
            } else {
                let p = (ph - DUTY) / (1.0 - DUTY);
                (
                    -0.5 * len + len * (0.5 - 0.5 * (std::f64::consts::PI * p).cos()),
                    p,
                )
            };
            let fw = hip_world([HIPS[i][0] + xr, HIPS[i][1]]);
            let ft = world.physics_terrain(fw[0], fw[1]);
            let g = world.contact_height(fw[0], fw[1]);
            let fz = if stance {
                g - ft.sinkage_m * (4.0 * prog).min(1.0)
            } else {
                g + clearance * (std::f64::consts::PI * prog).sin()
            };
            if stance && !self.contact[i] {
                // Touch-down: impact excites the body vibration mode.
                let dh = (g - self.last_land[i]).abs();
                if !self.first {
                    // Impact speed: a small gait part plus the landing height error (roughness).
                    let kick = (0.005 * ft.hardness * stroke.abs()
                        + 2.0 * dh.min(0.05) * (0.3 + 0.7 * ft.hardness))
                        * (0.8 + 0.2 * gauss(rng).abs());
                    self.vyv -= kick;
                }
                self.last_land[i] = g;
                let f = &mut self.feet[i];
                f.slip_d = [0.0; 3];
                (f.pen_n, f.pen_s, f.pen_ss) = (0.0, 0.0, 0.0);
            }
            self.contact[i] = stance;
            if stance {
                stance_z += fz;
                n_stance += 1;
            }
            let swing_speed = if stance {
                0.0
            } else {
                2.0 * len.abs() * GAIT_HZ / (1.0 - DUTY)
            };
            feet[i] = [xr, fz, if stance { prog } else { -prog }, swing_speed];
            self.foot_slip[i] = if stance { (stroke - nb.v).abs() } else { 0.0 };
            // Foot state: slip, ground normal and penetration below the visible surface.
            let f = &mut self.feet[i];
            let sink_rate = if stance && prog < 0.25 {
                ft.sinkage_m * 4.0 * DUTY.recip() * GAIT_HZ
            } else {
                0.0
            };
            f.slip_v = if stance {
                [-(stroke - nb.v), 0.0, -sink_rate]
            } else {
                [0.0; 3]
            };
            for k in 0..3 {
                f.slip_d[k] += f.slip_v[k] * dt;
            }
            let nw = world.normal(fw[0], fw[1]);
            // world -> body (yaw only; attitude is small)
            f.normal = [nw[0] * cy + nw[1] * sy, -nw[0] * sy + nw[1] * cy, nw[2]];
            if stance {
                let pen = world.surface_height(fw[0], fw[1]) - fz;
                f.pen_n += 1.0;
                f.pen_s += pen;
                f.pen_ss += pen * pen;
                f.pen_mean = f.pen_s / f.pen_n;
                f.pen_std = (f.pen_ss / f.pen_n - f.pen_mean * f.pen_mean)
                    .max(0.0)
                    .sqrt();
            }
        }
        self.first = false;
        // Body height: stance height controller plus gait bounce and the vibration mode.
        let z_target = stance_z / n_stance.max(1) as f64 + STAND;
        let wn = std::f64::consts::TAU * 2.5;
        let bounce = 0.9 * (2.0 * tau_g).cos();
        let acc = wn * wn * (z_target - self.zb) - 1.2 * wn * self.vzb + bounce;
        self.vzb += acc * dt;
        self.zb += self.vzb * dt;
        let wv = std::f64::consts::TAU * (12.0 + 18.0 * terr.hardness);
        let zeta = 0.12 + 0.3 * (1.0 - terr.hardness);
        let accv = -wv * wv * self.yv - 2.0 * zeta * wv * self.vyv;
        self.vyv += accv * dt;
        self.yv += self.vyv * dt;
        nb.az = acc + accv;
        nb.vz = self.vzb + self.vyv;
        nb.z = self.zb + self.yv;

        // Forces and torques.
        let slope = -nb.pitch * 2.0; // terrain slope along heading (attitude follows it halfway)
        let resist = MASS * GRAVITY * (2.5 * terr.rolling_resistance + 3.0 * terr.sinkage_m)
            + MASS * nb.ax
            + MASS * GRAVITY * slope.sin();
        // The vibration mode is a local structural mode (IMU mount), not a load on the legs.
        let f_tot = MASS * (GRAVITY + acc);
        let mut power = 40.0;
        let hip_z =
            |h: [f64; 2]| nb.z - h[0] * nb.pitch.sin() + h[1] * nb.roll.sin() * nb.pitch.cos();
        for i in 0..4 {
            let [xr, fz_world, prog, swing_speed] = feet[i];
            let zr = fz_world - hip_z(HIPS[i]);
            let (q1, q2) = ik(xr, zr);
            let side = if HIPS[i][1] > 0.0 { 1.0 } else { -1.0 };
            let q0 = -nb.roll + 0.02 * side * (tau_g + std::f64::consts::PI * PHASE[i] * 2.0).sin();
            let (fx, fzf) = if prog >= 0.0 {
                (
                    resist / n_stance.max(1) as f64,
                    f_tot / n_stance.max(1) as f64,
                )
            } else {
                (-20.0 * terr.vegetation_m * swing_speed, -1.5 * GRAVITY)
            };
            self.foot_force[i] = if prog >= 0.0 { fzf.max(0.0) } else { 0.0 };
            self.feet[i].pos = [HIPS[i][0] + xr, HIPS[i][1], zr];
            if prog >= 0.0 && fzf > 1.0 {
                self.feet[i].mu = lag(self.feet[i].mu, (fx / fzf).abs(), 0.05, dt);
            }
            let (c1, c12) = (q1.cos(), (q1 + q2).cos());
            let (s1, s12) = (q1.sin(), (q1 + q2).sin());
            let jx = [L1 * c1 + L2 * c12, L2 * c12];
            let jz = [L1 * s1 + L2 * s12, L2 * s12];
            let t1 = -(jx[0] * fx + jz[0] * fzf);
            let t2 = -(jx[1] * fx + jz[1] * fzf);
            let t0 = fzf * (0.03 * side + 0.4 * zr * nb.roll.sin());
            let qn = [q0, q1, q2];
            let tn = [t0, t1, t2];
            for k in 0..3 {
                let j = 3 * i + k;
                let qd = if self.t > 2.0 * dt {
                    (qn[k] - self.q[j]) / dt
                } else {
                    0.0
                };
                self.qd[j] = lag(self.qd[j], qd, 0.004, dt);
                self.q[j] = qn[k];
                self.tau[j] = tn[k];
                power += (tn[k] * self.qd[j]).abs() + 0.02 * tn[k] * tn[k];
            }
        }
        self.power_w = power;
        self.body = nb;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ik_round_trip() {
        let (q1, q2) = ik(0.1, -0.5);
        let x = L1 * q1.sin() + L2 * (q1 + q2).sin();
        let z = -(L1 * q1.cos() + L2 * (q1 + q2).cos());
        assert!((x - 0.1).abs() < 1e-9 && (z + 0.5).abs() < 1e-9);
    }
}
