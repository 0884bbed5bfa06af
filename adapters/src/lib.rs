//! # cotrate-adapters — the thin edges of COTRATE
//!
//! Everything that touches files or wire formats: MCAP logs with ROS 2 CDR messages, BorealTC
//! style CSV runs, and robot profiles in TOML. Adapters turn outside data into timestamped
//! scalar samples for the core and never panic on bad input.
