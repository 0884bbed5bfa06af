//! Inertial and odometry sensors on top of the body state.
//!
//! * IMU (100 Hz): specific force and angular rate in the body frame, averaged over the
//!   physics sub-steps of each sample (anti-aliasing like a real MEMS front end), with white
//!   noise and a per-run constant bias; orientation from an attitude filter whose yaw drifts.
//! * Odometry (state estimator): body twist with noise and a slowly varying bias, pose
//!   integrated from that twist, so the pose drifts away from the truth over a run. The twist
//!   observes the true ground speed, so commanded vs measured velocity reveals slip.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::robot::{gauss, quaternion, Body, GRAVITY};

/// One IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    pub orientation: [f64; 4],
    pub gyro: [f64; 3],
    pub accel: [f64; 3],
}

/// IMU model.
#[derive(Debug, Clone)]
pub struct Imu {
    acc: [f64; 3],
    gyr: [f64; 3],
    n: u32,
    bias_a: [f64; 3],
    bias_g: [f64; 3],
    yaw_err: f64,
}

impl Imu {
    pub fn new(rng: &mut ChaCha8Rng) -> Self {
        let mut b = || rng.gen_range(-1.0..1.0);
        Imu {
            acc: [0.0; 3],
            gyr: [0.0; 3],
            n: 0,
            bias_a: [0.02 * b(), 0.02 * b(), 0.03 * b()],
            bias_g: [0.0008 * b(), 0.0008 * b(), 0.0008 * b()],
            yaw_err: 0.0,
        }
    }

    /// Add one physics step of the body motion.
    pub fn accumulate(&mut self, b: &Body, dt: f64) {
        let (sy, cy) = b.yaw.sin_cos();
        let a_lat = b.v * b.yaw_rate;
        let aw = [
            b.ax * cy - a_lat * sy,
            b.ax * sy + a_lat * cy,
            b.az + GRAVITY,
        ];
        let r = b.rotation();
        for (k, acc) in self.acc.iter_mut().enumerate() {
            // f_body = R^T a_world
            *acc += r[0][k] * aw[0] + r[1][k] * aw[1] + r[2][k] * aw[2];
        }
        for (g, w) in self.gyr.iter_mut().zip(b.omega_body()) {
            *g += w;
        }
        self.n += 1;
        self.yaw_err += 0.0005 * dt;
    }

    /// Emit a sample (mean of the accumulated steps plus noise) and reset.
    pub fn sample(&mut self, b: &Body, rng: &mut ChaCha8Rng) -> ImuSample {
        let n = self.n.max(1) as f64;
        let mut accel = [0.0; 3];
        let mut gyro = [0.0; 3];
        for k in 0..3 {
            accel[k] = self.acc[k] / n + self.bias_a[k] + 0.03 * gauss(rng);
            gyro[k] = self.gyr[k] / n + self.bias_g[k] + 0.003 * gauss(rng);
        }
        self.acc = [0.0; 3];
        self.gyr = [0.0; 3];
        self.n = 0;
        let orientation = quaternion(
            b.roll + 0.002 * gauss(rng),
            b.pitch + 0.002 * gauss(rng),
            b.yaw + self.yaw_err,
        );
        ImuSample {
            orientation,
            gyro,
            accel,
        }
    }
}

/// One odometry sample (pose in `odom`, twist in `base_link`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomSample {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    pub linear: [f64; 3],
    pub angular: [f64; 3],
}

/// Odometry / state-estimator model.
#[derive(Debug, Clone)]
pub struct Odometer {
    x: f64,
    y: f64,
    yaw: f64,
    bias_v: f64,
    bias_w: f64,
    last: OdomSample,
}

impl Odometer {
    /// Starts at the true pose: `odom` coincides with `world` at t = 0.
    pub fn new(b: &Body, rng: &mut ChaCha8Rng) -> Self {
        Odometer {
            x: b.x,
            y: b.y,
            yaw: b.yaw,
            bias_v: rng.gen_range(-0.01..0.01),
            bias_w: rng.gen_range(-0.004..0.004),
            last: OdomSample {
                position: [b.x, b.y, b.z],
                orientation: b.quaternion(),
                linear: [0.0; 3],
                angular: [0.0; 3],
            },
        }
    }

    /// Integrate one physics step.
    pub fn step(&mut self, b: &Body, dt: f64, rng: &mut ChaCha8Rng) {
        let w = b.omega_body();
        let v = b.v * (1.0 + self.bias_v) + 0.01 * gauss(rng);
        let vy = b.vy + 0.005 * gauss(rng);
        let wz = w[2] + self.bias_w + 0.002 * gauss(rng);
        let (sy, cy) = self.yaw.sin_cos();
        let cp = b.pitch.cos();
        self.x += (v * cp * cy - vy * sy) * dt;
        self.y += (v * cp * sy + vy * cy) * dt;
        self.yaw += wz * dt;
        self.last = OdomSample {
            position: [self.x, self.y, b.z],
            orientation: quaternion(b.roll, b.pitch, self.yaw),
            linear: [v, vy, b.vz * cp + 0.005 * gauss(rng)],
            angular: [w[0] + 0.002 * gauss(rng), w[1] + 0.002 * gauss(rng), wz],
        };
    }

    /// Latest estimate.
    pub fn sample(&self) -> OdomSample {
        self.last
    }
}
