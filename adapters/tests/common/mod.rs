//! Shared paths and helpers of the adapter tests (real data under `../shared/data`).
#![allow(dead_code)]

pub mod python;
pub mod samples;

use std::path::PathBuf;

pub const JACKAL_MCAP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/data/ros2_jackal/jackal_imu_odom.mcap"
);
pub const BOREALTC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data/borealtc");

pub fn jackal_bytes() -> Vec<u8> {
    std::fs::read(JACKAL_MCAP).expect("the Jackal log is part of ../shared/data")
}

pub fn borealtc() -> PathBuf {
    PathBuf::from(BOREALTC)
}
