//! Workspace-level integration tests live in `tests/tests/`; this crate only hosts them.
