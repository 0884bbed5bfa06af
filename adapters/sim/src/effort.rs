//! Ground-truth terrain effort (paper, Sec. "Evaluation": `u_i`, mean motor power per
//! terrain, normalised): for each terrain the robot model drives at its nominal speed for
//! 12 s over a flat field of that terrain, turning for 3 s of every 11 like the mission loops (same physics as the log, fixed seed),
//! and the mean motor power after a 2 s settle is the terrain's power. Effort is min-max
//! normalised over the robot's terrains, `u = (power - min) / (max - min)`: the easiest
//! terrain 0, the hardest 1 (the paper's scale: its EPL reaches 0.02 on Husky E2, which a
//! `power / max` scale, whose easiest terrain sits at 0.2-0.4, never allows).
//! Independent of the run seed, so every log of a robot carries the same table.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::legged::Spot;
use super::robot::{Command, PHYSICS_DT};
use super::terrain::TERRAINS;
use super::wheeled::Husky;
use super::world::{Layout, World};
use super::Robot;

/// Nominal driving speed (m/s) of each robot.
pub fn nominal_speed(robot: Robot) -> f64 {
    match robot {
        Robot::Spot => 1.0,
        Robot::Husky => 1.0,
    }
}

/// The effort drive: straight, with a 0.3 rad/s turn for 3 s of every 11 s.
fn drive(robot: Robot, k: usize) -> Command {
    let t = k as f64 * PHYSICS_DT;
    let w = if t % 11.0 >= 8.0 { 0.3 } else { 0.0 };
    Command {
        v: nominal_speed(robot),
        vy: 0.0,
        w,
    }
}

/// Mean motor power (W) per terrain id and the min-max normalised effort in [0, 1].
pub fn effort_table(robot: Robot) -> (Vec<f64>, Vec<f64>) {
    let mut power = Vec::with_capacity(TERRAINS.len());
    for id in 0..TERRAINS.len() {
        let layout = Layout {
            origin: [-4.0, -12.0],
            size: [24.0, 24.0],
            background: id as u8,
            patches: Vec::new(),
            obstacles: Vec::new(),
            hills_m: 0.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0xE_FF0_u64 + id as u64);
        let world = World::build(&layout, 0.1, &mut rng);
        let steps = (12.0 / PHYSICS_DT) as usize;
        let settle = (2.0 / PHYSICS_DT) as usize;
        let mut sum = 0.0;
        match robot {
            Robot::Spot => {
                let mut r = Spot::new(0.0, 0.0, 0.0, &world);
                for k in 0..steps {
                    r.step(drive(robot, k), &world, &mut rng);
                    if k >= settle {
                        sum += r.power_w;
                    }
                }
            }
            Robot::Husky => {
                let mut r = Husky::new(0.0, 0.0, 0.0, &world);
                for k in 0..steps {
                    r.step(drive(robot, k), &world, &mut rng);
                    if k >= settle {
                        sum += r.power_w;
                    }
                }
            }
        }
        power.push(sum / (steps - settle) as f64);
    }
    let max = power.iter().cloned().fold(f64::MIN, f64::max);
    let min = power.iter().cloned().fold(f64::MAX, f64::min);
    let span = (max - min).max(1e-9);
    let effort = power.iter().map(|p| (p - min) / span).collect();
    (power, effort)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asphalt_is_easier_than_sand_and_effort_spans_zero_to_one() {
        for robot in [Robot::Spot, Robot::Husky] {
            let (p, e) = effort_table(robot);
            assert!(p[0] < p[9], "{robot:?}: {p:?}");
            assert!(e.iter().all(|v| (0.0..=1.0).contains(v)), "{e:?}");
            // Min-max: the easiest terrain is 0, the hardest 1.
            assert_eq!(e.iter().cloned().fold(f64::MAX, f64::min), 0.0);
            assert_eq!(e.iter().cloned().fold(f64::MIN, f64::max), 1.0);
        }
    }
}
