//! Prints the ground-truth effort table of both robots (developer probe).
use cotrate_adapters::sim::*;
fn main() {
    for robot in [Robot::Spot, Robot::Husky] {
        let (p, e) = effort::effort_table(robot);
        for (i, t) in terrain::TERRAINS.iter().enumerate() {
            println!("{:?} {:20} {:8.1} W  effort {:.3}", robot, t.name, p[i], e[i]);
        }
    }
}
