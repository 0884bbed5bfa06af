//! Stand-alone driver of the simulated world (the `cotrate sim` command wraps the same calls):
//!
//! ```text
//! cargo run --release -p cotrate-sim --example sim -- log spot continual 600 0 out.mcap [camera_hz] [WxH]
//! cargo run --release -p cotrate-sim --example sim -- sheet spot 0 docs/sim_contact_sheet_spot.png
//! cargo run --release -p cotrate-sim --example sim -- topdown E1 0 docs/sim_topdown_E1.png
//! ```

use std::path::Path;
use std::time::Instant;

use cotrate_sim::{render_contact_sheet, render_top_down, simulate, Robot, Scenario, SimConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| {
        a.get(i)
            .map(String::as_str)
            .ok_or("missing argument, see the example's docs")
    };
    match arg(0)? {
        "log" => {
            let mut cfg = SimConfig {
                robot: arg(1)?.parse::<Robot>()?,
                scenario: arg(2)?.parse::<Scenario>()?,
                seconds: arg(3)?.parse()?,
                seed: arg(4)?.parse()?,
                ..SimConfig::default()
            };
            if let Some(hz) = a.get(6) {
                cfg.camera_hz = hz.parse()?;
            }
            if let Some(sz) = a.get(7) {
                let (w, h) = sz.split_once('x').ok_or("size is WxH")?;
                cfg.camera_size = (w.parse()?, h.parse()?);
            }
            let start = Instant::now();
            let s = simulate(&cfg, Path::new(arg(5)?), &mut |_| {})?;
            let dt = start.elapsed().as_secs_f64();
            println!(
                "wrote {} ({} messages, {:.1} MB) in {:.2} s",
                s.out.display(),
                s.messages,
                s.bytes as f64 / 1e6,
                dt
            );
            for (t, n) in &s.topics {
                println!("  {t:32} {n}");
            }
            println!("visit order: {}", s.visit_order.join(", "));
            for (t, p) in &s.measured_power_w {
                println!("  power {t:20} {p:8.1} W");
            }
        }
        "sheet" => render_contact_sheet(
            arg(1)?.parse()?,
            arg(2)?.parse()?,
            (320, 240),
            Path::new(arg(3)?),
        )?,
        "topdown" => render_top_down(arg(1)?.parse()?, arg(2)?.parse()?, 8.0, Path::new(arg(3)?))?,
        other => return Err(format!("unknown mode {other}").into()),
    }
    Ok(())
}
