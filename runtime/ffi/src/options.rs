//! [`cotrate_open_with`]: opening a core from a [`CotrateOptions`] struct, the way to open
//! one with vision (a backbone model), and the struct that later settings are appended to.
//!
//! Versioning: the host sets `struct_size = sizeof(CotrateOptions)` as its header declares
//! it. Fields are only ever appended; the library reads the first `struct_size` bytes and
//! gives every field past them its default, so a host built against an older header keeps
//! working. A size below the first version's or above this library's is refused
//! (`COTRATE_E_STRUCT_SIZE`).

use std::ffi::c_char;
use std::mem::{offset_of, size_of};

use crate::status::CallError;
use crate::{arg_str, open, open_or_message, CotrateCore, OpenArgs};

/// How to open a core. Zero-initialise it, set `struct_size` and the fields wanted.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CotrateOptions {
    /// `sizeof(CotrateOptions)` as the host was compiled with (ABI versioning).
    pub struct_size: usize,
    /// Path of a TOML robot profile (or a bundled profile's name); required.
    pub profile: *const c_char,
    /// A `cotrate run --save` checkpoint to resume from, or NULL.
    pub checkpoint: *const c_char,
    /// Backbone ONNX model: with a profile `[camera]`, the vision rate group runs
    /// (`cotrate_push_image`, `cotrate_poll_traversability`). NULL: no vision.
    pub backbone_model: *const c_char,
    /// 1 = replay semantics (adoption at fixed cycles, bit-identical to `cotrate run`),
    /// 0 = live.
    pub deterministic: i32,
    /// `COTRATE_LANES_THREADS` (0, the default: the perception and map lanes on threads of
    /// their own), `COTRATE_LANES_SINGLE` (stepped in turn inside `cotrate_advance`) or
    /// `COTRATE_LANES_EXTERNAL` (the host's own tasks call `cotrate_step_lane`). Every mode
    /// gives the same outputs in deterministic mode.
    pub lanes: u32,
    /// 1: the four placement fields below replace the profile's `[timing]` ones; 0 (the
    /// zero-initialised default): the profile's.
    pub lane_placement: i32,
    /// Nice value (-20..=19) of the perception lane's thread.
    pub perception_nice: i32,
    /// CPU the perception lane's thread is pinned to; negative: any.
    pub perception_cpu: i32,
    /// Nice value of the map lane's thread.
    pub map_nice: i32,
    /// CPU the map lane's thread is pinned to; negative: any.
    pub map_cpu: i32,
}

/// Bytes of the first version of [`CotrateOptions`] (up to `deterministic`).
const FIRST_VERSION_SIZE: usize = offset_of!(CotrateOptions, deterministic) + size_of::<i32>();

impl Default for CotrateOptions {
    fn default() -> Self {
        CotrateOptions {
            struct_size: size_of::<CotrateOptions>(),
            profile: std::ptr::null(),
            checkpoint: std::ptr::null(),
            backbone_model: std::ptr::null(),
            deterministic: 1,
            lanes: crate::COTRATE_LANES_THREADS,
            lane_placement: 0,
            perception_nice: 5,
            perception_cpu: -1,
            map_nice: 5,
            map_cpu: -1,
        }
    }
}

impl CotrateOptions {
    /// The host's options, fields past its `struct_size` at their defaults.
    ///
    /// # Safety
    /// `p` is NULL or points to at least `(*p).struct_size` readable bytes.
    unsafe fn read(p: *const CotrateOptions) -> Result<CotrateOptions, CallError> {
        if p.is_null() {
            return Err(CallError::Null { arg: "opts" });
        }
        // SAFETY: non-NULL; `struct_size` is the first member of every version.
        let got = unsafe { p.cast::<usize>().read_unaligned() };
        let max = size_of::<CotrateOptions>();
        if !(FIRST_VERSION_SIZE..=max).contains(&got) {
            return Err(CallError::StructSize {
                got,
                min: FIRST_VERSION_SIZE,
                max,
            });
        }
        let mut out = CotrateOptions::default();
        // SAFETY: `got` bytes are readable (the caller's contract), `got <= size_of` of the
        // destination, and every field is plain data valid for any bytes.
        unsafe {
            std::ptr::copy_nonoverlapping(
                p.cast::<u8>(),
                (&mut out as *mut CotrateOptions).cast::<u8>(),
                got,
            );
        }
        Ok(out)
    }
}

/// Open a core from `opts` (see [`CotrateOptions`]). NULL on error (`COTRATE_E_STRUCT_SIZE`
/// for an unknown `struct_size`, a profile that does not load, a model that does not load,
/// ...), with a one-line message in `err` (`err_len` bytes including the NUL; `err` may be
/// NULL).
///
/// # Safety
/// `opts` is NULL or points to a `CotrateOptions` of at least its `struct_size` bytes whose
/// strings are NULL or NUL-terminated; `err` is NULL or points to `err_len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn cotrate_open_with(
    opts: *const CotrateOptions,
    err: *mut c_char,
    err_len: usize,
) -> *mut CotrateCore {
    // SAFETY: the caller's contract on `err`.
    unsafe {
        open_or_message(
            || {
                // SAFETY: the caller's contract on `opts` and its strings.
                let o = CotrateOptions::read(opts)?;
                let args = OpenArgs {
                    profile: arg_str(o.profile, "profile")?,
                    checkpoint: arg_str(o.checkpoint, "checkpoint")?,
                    model: arg_str(o.backbone_model, "backbone_model")?,
                    deterministic: o.deterministic != 0,
                    lanes: crate::lanes::lane_mode(o.lanes)?,
                    placement: (o.lane_placement != 0).then_some(crate::lanes::Placement {
                        perception_nice: o.perception_nice,
                        perception_cpu: o.perception_cpu,
                        map_nice: o.map_nice,
                        map_cpu: o.map_cpu,
                    }),
                };
                open(&args)
            },
            err,
            err_len,
        )
    }
}
