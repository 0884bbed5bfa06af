//! # cotrate-core — the realtime core of COTRATE
//!
//! Pure computation: no I/O, no threads, no clock. Every stage is a struct whose `new`
//! allocates all it will ever need and whose per-sample / per-window call allocates nothing.
//! Time is always an argument (seconds of log or robot time).
//!
//! Stages, in the order data flows through them (paper, "Technical Approach"):
//!
//! | module | paper | what it owns |
//! |---|---|---|
//! | [`profile`] | Supp. Tab. hyper-parameters | robot profile: channels, W, S, rates, learning settings |
//! | [`sync`] | "temporally align ... linearly interpolate lower-frequency sensors" | [`sync::ChannelSync`] |
//! | [`window`] | frames `X_t in R^{W x S}` | [`window::WindowRing`] |
//! | [`normalize`] | channel normalisation | [`normalize::RunningNorm`] |
//! | [`vae`] | score VAE, losses KL/REC/VIC/INC | [`vae::ScoreVae`] and its trainer |
//! | [`replay`] | full sensor replay, 20:80 old:new | [`replay::SensorReplay`] |
//! | [`score`] | `T_S = cos(P_A, P_t)`, trailing minimum | [`score::ReferenceLatent`], [`score::TrailingMin`] |
//! | [`baselines`] | vibration, traction (WVN), raw torque | score sources behind [`source::ScoreSource`] |

pub mod error;
pub mod profile;
pub mod source;

pub use error::CoreError;
