//! Status codes of the C ABI and the typed error behind each (`CallError`), with the fixed
//! buffer a failed call's message is written into (no allocation for an error either).

use std::fmt::Write as _;

use cotrate_runtime::RuntimeError;

/// Success.
pub const COTRATE_OK: i32 = 0;
/// A pointer argument is NULL.
pub const COTRATE_E_NULL: i32 = -1;
/// A string argument is not UTF-8.
pub const COTRATE_E_UTF8: i32 = -2;
/// The channel index is not below `cotrate_channel_count`.
pub const COTRATE_E_CHANNEL: i32 = -3;
/// A stamp or value is NaN or infinite (a pose's zero quaternion included).
pub const COTRATE_E_NOT_FINITE: i32 = -4;
/// The stamp is before the previous stamp pushed on the same channel (for poses: not after
/// the previous pose).
pub const COTRATE_E_TIME_BACKWARDS: i32 = -5;
/// The input queue between two cycles is full: advance more often (the sample or cloud is
/// dropped; clouds are counted as `cotrate run` counts them).
pub const COTRATE_E_QUEUE_FULL: i32 = -6;
/// The core failed (the trainer thread stopped, a checkpoint could not be written, ...):
/// `cotrate_last_error` says what. The core may still be closed.
pub const COTRATE_E_RUNTIME: i32 = -7;
/// A Rust panic was caught at the boundary; the core should be closed.
pub const COTRATE_E_PANIC: i32 = -8;
/// The rate-group index is not below `COTRATE_TIMING_GROUPS`.
pub const COTRATE_E_GROUP: i32 = -9;
/// `CotrateOptions.struct_size` is not a size this library knows (set it to
/// `sizeof(CotrateOptions)`).
pub const COTRATE_E_STRUCT_SIZE: i32 = -10;
/// The core has no stage for this input or output: images without a backbone model or a
/// profile `[camera]`, clouds, goals and maps without a `[lidar]`, poses without a `[pose]`.
pub const COTRATE_E_NO_STAGE: i32 = -11;
/// The image encoding is not one of `COTRATE_ENCODING_*`.
pub const COTRATE_E_ENCODING: i32 = -12;
/// The image is empty or larger than the profile's camera (`[camera] width`, `height`).
pub const COTRATE_E_IMAGE_SIZE: i32 = -13;
/// The image's `stride` is shorter than a row, or `len` shorter than `stride * (height - 1)`
/// plus one row.
pub const COTRATE_E_IMAGE_LAYOUT: i32 = -14;
/// A nanosecond stamp is negative where the core keeps it unsigned (images, poses, clouds).
pub const COTRATE_E_STAMP: i32 = -15;
/// The caller's buffer is too small: the size needed was written to the size outputs
/// (`width` and `height`, `n_points`, `CotrateGrid`) and the data stays new for the next poll.
pub const COTRATE_E_BUFFER_TOO_SMALL: i32 = -16;
/// An unknown lane mode in `CotrateOptions`, or a lane `cotrate_step_lane` cannot step (no
/// such lane, or the core was not opened with `COTRATE_LANES_EXTERNAL`).
pub const COTRATE_E_LANE: i32 = -17;

/// Longest error message kept (bytes, without the terminating NUL).
pub(crate) const ERR_CAP: usize = 255;

/// What went wrong in a call, before it becomes a status code and a message.
#[derive(Debug, thiserror::Error)]
pub(crate) enum CallError {
    #[error("`{arg}` is NULL")]
    Null { arg: &'static str },
    #[error("`{arg}` is not UTF-8")]
    Utf8 { arg: &'static str },
    #[error("channel {channel} out of range (the profile has {count})")]
    Channel { channel: u32, count: usize },
    #[error("{what} is not finite")]
    NotFinite { what: &'static str },
    #[error("channel {channel}: stamp {t:.6} s is before the previous one ({last:.6} s)")]
    TimeBackwards { channel: u32, t: f64, last: f64 },
    #[error("pose at {t:.6} s is not after the previous pose")]
    PoseBackwards { t: f64 },
    #[error("input queue full: {what} dropped (advance more often)")]
    QueueFull { what: &'static str },
    #[error("panic inside the core")]
    Panic,
    #[error("rate group {group} out of range (there are {count})")]
    Group { group: u32, count: u32 },
    #[error("CotrateOptions.struct_size {got}: this library knows {min}..={max}")]
    StructSize { got: usize, min: usize, max: usize },
    #[error("no {stage} in this core ({why})")]
    NoStage {
        stage: &'static str,
        why: &'static str,
    },
    #[error("image encoding {encoding} unknown (COTRATE_ENCODING_*)")]
    Encoding { encoding: u32 },
    #[error("image {width} x {height} outside 1 x 1 ..= the camera's {max_width} x {max_height}")]
    ImageSize {
        width: u32,
        height: u32,
        max_width: u32,
        max_height: u32,
    },
    #[error("image stride {stride} / len {len}: a row needs {row} bytes, the image {needed}")]
    ImageLayout {
        stride: usize,
        len: usize,
        row: usize,
        needed: usize,
    },
    #[error("{what} stamp {stamp_ns} ns is negative")]
    Stamp { what: &'static str, stamp_ns: i64 },
    #[error("{what}: buffer holds {cap}, {needed} needed")]
    BufferTooSmall {
        what: &'static str,
        cap: usize,
        needed: usize,
    },
    #[error("lane {lane}: not a lane mode (COTRATE_LANES_*) or not an external lane of this core")]
    Lane { lane: u32 },
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    #[error(transparent)]
    Adapter(#[from] cotrate_adapters::AdapterError),
    #[error(transparent)]
    Core(#[from] cotrate_core::CoreError),
}

impl CallError {
    pub(crate) fn code(&self) -> i32 {
        match self {
            CallError::Null { .. } => COTRATE_E_NULL,
            CallError::Utf8 { .. } => COTRATE_E_UTF8,
            CallError::Channel { .. } => COTRATE_E_CHANNEL,
            CallError::NotFinite { .. } => COTRATE_E_NOT_FINITE,
            CallError::TimeBackwards { .. } | CallError::PoseBackwards { .. } => {
                COTRATE_E_TIME_BACKWARDS
            }
            CallError::QueueFull { .. } => COTRATE_E_QUEUE_FULL,
            CallError::Panic => COTRATE_E_PANIC,
            CallError::Group { .. } => COTRATE_E_GROUP,
            CallError::StructSize { .. } => COTRATE_E_STRUCT_SIZE,
            CallError::NoStage { .. } => COTRATE_E_NO_STAGE,
            CallError::Encoding { .. } => COTRATE_E_ENCODING,
            CallError::ImageSize { .. } => COTRATE_E_IMAGE_SIZE,
            CallError::ImageLayout { .. } => COTRATE_E_IMAGE_LAYOUT,
            CallError::Stamp { .. } => COTRATE_E_STAMP,
            CallError::BufferTooSmall { .. } => COTRATE_E_BUFFER_TOO_SMALL,
            CallError::Lane { .. } => COTRATE_E_LANE,
            CallError::Runtime(_) | CallError::Adapter(_) | CallError::Core(_) => COTRATE_E_RUNTIME,
        }
    }
}

/// A `fmt::Write` into a fixed byte buffer that truncates at a char boundary.
struct Fixed<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl std::fmt::Write for Fixed<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let room = self.buf.len().saturating_sub(1 + self.len);
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

/// Write `msg` NUL-terminated (truncated) into `buf`, without allocating.
pub(crate) fn write_message(buf: &mut [u8], msg: &dyn std::fmt::Display) {
    if buf.is_empty() {
        return;
    }
    let mut w = Fixed { buf, len: 0 };
    let _ = write!(w, "{msg}");
    let len = w.len;
    buf[len] = 0;
}
