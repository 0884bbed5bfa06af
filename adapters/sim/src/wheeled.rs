//! Husky-like skid-steer robot: 4 wheels, one motor per side, wheel speed controllers.
//!
//! How terrain reaches the sensors:
//! * rolling resistance + sinkage (bulldozing) + slope + acceleration -> traction force per
//!   side -> wheel torque -> motor current (`I = tau / k_t + I_0`) and electrical power;
//! * lateral friction -> skid-steer turning resistance moment -> left/right torque split;
//! * roughness spectrum under each wheel (averaged over the contact patch) -> tyre
//!   spring-damper -> body heave, pitch and roll -> IMU; bumps also load the wheel (torque
//!   ripple);
//! * slip -> body slower than wheel surface speed, yaw rate below the command.

use rand_chacha::ChaCha8Rng;

use super::robot::{gauss, lag, slip_ratio, Body, Command, GRAVITY, PHYSICS_DT};
use super::world::World;

pub const MASS: f64 = 50.0;
pub const RADIUS: f64 = 0.165;
pub const TRACK: f64 = 0.555;
pub const WHEELBASE: f64 = 0.512;
/// Motor torque constant at the wheel (N m / A) and no-load current (A).
pub const K_T: f64 = 1.1;
pub const I_0: f64 = 1.2;
pub const BUS_V: f64 = 24.0;
/// Wheel names in the published order.
pub const WHEELS: [&str; 4] = [
    "front_left_wheel",
    "front_right_wheel",
    "rear_left_wheel",
    "rear_right_wheel",
];
const WHEEL_POS: [[f64; 2]; 4] = [
    [0.5 * WHEELBASE, 0.5 * TRACK],
    [0.5 * WHEELBASE, -0.5 * TRACK],
    [-0.5 * WHEELBASE, 0.5 * TRACK],
    [-0.5 * WHEELBASE, -0.5 * TRACK],
];
const RIDE: f64 = 0.25;
/// Winding resistance (ohm), battery internal resistance (ohm), thermal resistance (K/W) and
/// capacity (J/K) of a motor.
const R_MOTOR: f64 = 0.4;
const R_BATT: f64 = 0.05;
const R_TH: f64 = 2.0;
const C_TH: f64 = 300.0;
/// Names of the 1 Hz status values (HuskyStatus fields), in the published order.
pub const STATUS: [&str; 7] = [
    "left_driver_current",
    "right_driver_current",
    "battery_voltage",
    "left_driver_voltage",
    "right_driver_voltage",
    "left_motor_temp",
    "right_motor_temp",
];

/// Husky state and its latest wheel / motor quantities.
#[derive(Debug, Clone)]
pub struct Husky {
    pub body: Body,
    /// Wheel angular position (rad) and velocity (rad/s), joint order [`WHEELS`].
    pub wheel_pos: [f64; 4],
    pub wheel_vel: [f64; 4],
    pub wheel_tau: [f64; 4],
    /// Motor current per side (left, right), A.
    pub current: [f64; 2],
    pub power_w: f64,
    /// Battery voltage (V), driver output voltage per side (V), motor temperature per side (C).
    pub battery_v: f64,
    pub driver_v: [f64; 2],
    pub motor_temp: [f64; 2],
    charge_j: f64,
    zb: f64,
    vzb: f64,
    pitch_v: f64,
    roll_v: f64,
    pub t: f64,
}

impl Husky {
    pub fn new(x: f64, y: f64, yaw: f64, world: &World) -> Self {
        let z = world.solid_height(x, y) + RIDE;
        Husky {
            body: Body {
                x,
                y,
                z,
                yaw,
                ..Body::default()
            },
            wheel_pos: [0.0; 4],
            wheel_vel: [0.0; 4],
            wheel_tau: [0.0; 4],
            current: [I_0; 2],
            power_w: 0.0,
            battery_v: BUS_V + 2.0,
            driver_v: [0.0; 2],
            motor_temp: [22.0; 2],
            charge_j: 0.0,
            zb: z,
            vzb: 0.0,
            pitch_v: 0.0,
            roll_v: 0.0,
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
        // Wheel speed controllers: skid steering needs a wider effective track.
        let b_eff = TRACK * (1.0 + 0.9 * terr.lateral_friction);
        let set = [
            (cmd.v - 0.5 * cmd.w * b_eff) / RADIUS,
            (cmd.v + 0.5 * cmd.w * b_eff) / RADIUS,
        ];
        let (sy, cy) = b.yaw.sin_cos();
        let wheel_world = |p: [f64; 2]| [b.x + p[0] * cy - p[1] * sy, b.y + p[0] * sy + p[1] * cy];
        // Contact heights: micro-roughness averaged over the tyre patch, minus sinkage.
        let mut hc = [0.0f64; 4];
        let mut bump = [0.0f64; 4];
        for i in 0..4 {
            let p = wheel_world(WHEEL_POS[i]);
            let ft = world.physics_terrain(p[0], p[1]);
            let (fx, fy) = (0.04 * cy, 0.04 * sy);
            let front = world.contact_height(p[0] + fx, p[1] + fy);
            let back = world.contact_height(p[0] - fx, p[1] - fy);
            hc[i] = (front + back + world.contact_height(p[0], p[1])) / 3.0 - ft.sinkage_m;
            bump[i] = (front - back) / 0.08; // local slope the wheel climbs
        }
        // Loads.
        let v_prev = b.v;
        let slope_pitch = ((hc[2] + hc[3]) - (hc[0] + hc[1])).atan2(2.0 * WHEELBASE);
        let slope_roll = ((hc[0] + hc[2]) - (hc[1] + hc[3])).atan2(2.0 * TRACK);
        let resist = MASS * GRAVITY * (terr.rolling_resistance + 1.5 * terr.sinkage_m)
            + MASS * b.ax
            - MASS * GRAVITY * slope_pitch.sin();
        // Skid-steer turning resistance; the tyres' lateral scrub is partly relieved by the
        // suspension and tyre compliance (factor 0.3).
        let m_turn = 0.3 * terr.lateral_friction * MASS * GRAVITY * WHEELBASE / 4.0
            * (b.yaw_rate / 0.1).tanh();
        let side_force = [0.5 * resist - m_turn / TRACK, 0.5 * resist + m_turn / TRACK];
        let mut power = 0.0;
        for side in 0..2 {
            let (fw, rw) = (side, side + 2);
            let tau_side = RADIUS * side_force[side];
            for (k, w) in [fw, rw].into_iter().enumerate() {
                let ripple = 0.25 * MASS * GRAVITY * RADIUS * bump[w].clamp(-0.5, 0.5);
                let tau = 0.5 * tau_side + ripple * (0.9 + 0.1 * k as f64);
                // Load droops the speed controller slightly; encoder-level jitter.
                let target = set[side] - 0.015 * tau;
                self.wheel_vel[w] = lag(self.wheel_vel[w], target, 0.08, dt) + 0.002 * gauss(rng);
                self.wheel_pos[w] += self.wheel_vel[w] * dt;
                self.wheel_tau[w] = tau;
            }
            let tau_motor = self.wheel_tau[fw] + self.wheel_tau[rw];
            let omega = 0.5 * (self.wheel_vel[fw] + self.wheel_vel[rw]);
            let i = tau_motor / K_T + I_0 * (omega / 0.5).tanh();
            self.current[side] = i;
            power += BUS_V * i.abs();
            // Driver voltage: back-EMF plus winding drop; motor heats with I^2 R.
            self.driver_v[side] = K_T * omega + R_MOTOR * i;
            let heat = i * i * R_MOTOR - (self.motor_temp[side] - 22.0) / R_TH;
            self.motor_temp[side] += heat / C_TH * dt;
        }
        self.power_w = power;
        self.charge_j += power * dt;
        // Open-circuit voltage falls with energy drawn (a 2 kJ/V lead-acid-like slope).
        self.battery_v = BUS_V + 2.0
            - self.charge_j / 2.0e5
            - R_BATT * (self.current[0].abs() + self.current[1].abs());
        // Body: slower than the wheels' surface speed by the slip ratio.
        let mut nb = b;
        let v_wheels = RADIUS * 0.25 * self.wheel_vel.iter().sum::<f64>();
        let w_wheels = RADIUS
            * ((self.wheel_vel[1] + self.wheel_vel[3]) - (self.wheel_vel[0] + self.wheel_vel[2]))
            / (2.0 * b_eff);
        nb.v = v_wheels * (1.0 - s);
        nb.yaw_rate = w_wheels * (1.0 - 1.2 * s);
        nb.ax = (nb.v - v_prev) / dt;
        nb.yaw += nb.yaw_rate * dt;
        let (sy2, cy2) = nb.yaw.sin_cos();
        nb.x += nb.v * cy2 * dt;
        nb.y += nb.v * sy2 * dt;
        nb.vy = 0.0;
        // Tyre spring-damper: heave, pitch, roll.
        let z_target = 0.25 * hc.iter().sum::<f64>() + RIDE;
        let wn = std::f64::consts::TAU * 7.0;
        let acc = wn * wn * (z_target - self.zb) - 2.0 * 0.18 * wn * self.vzb;
        self.vzb += acc * dt;
        self.zb += self.vzb * dt;
        let wa = std::f64::consts::TAU * 5.0;
        let pa = wa * wa * (slope_pitch - b.pitch) - 2.0 * 0.25 * wa * self.pitch_v;
        let ra = wa * wa * (slope_roll - b.roll) - 2.0 * 0.25 * wa * self.roll_v;
        self.pitch_v += pa * dt;
        self.roll_v += ra * dt;
        nb.pitch = b.pitch + self.pitch_v * dt;
        nb.roll = b.roll + self.roll_v * dt;
        nb.pitch_rate = self.pitch_v;
        nb.roll_rate = self.roll_v;
        nb.z = self.zb;
        nb.vz = self.vzb;
        nb.az = acc;
        self.body = nb;
    }
}
