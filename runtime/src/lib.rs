//! # cotrate (runtime) — the cyclic executive, trainer thread, checkpoints, backbone and CLI
