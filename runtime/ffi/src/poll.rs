//! Read-back into caller buffers: the latest traversability map of the vision group, the
//! latest 2.5-D cost grid and the latest planned path, each with its stamp; and the output
//! digest of the run so far.
//!
//! Each poll returns 1 when there is something new since the last successful poll of the
//! same kind (written into the caller's buffers), 0 when there is nothing new, or a negative
//! error code: `COTRATE_E_NO_STAGE` when the core has no such stage,
//! `COTRATE_E_BUFFER_TOO_SMALL` (the size needed is written to the size outputs and the data
//! stays new). "New" follows the groups' counters (maps made, 2.5-D updates, plans), so a
//! poll never changes what the core computes. Allocation-free except `cotrate_digest`.

use std::ffi::c_char;

use cotrate_runtime::executive::{Executive, RATE_GROUPS};
use cotrate_runtime::out_mcap::costmap_cells;

use crate::status::{write_message, CallError, COTRATE_OK};
use crate::{with_core, CotrateCore};

/// Index of the planning group in `RATE_GROUPS`.
const PLANNING: usize = 4;

/// The counters at the last successful poll of each kind.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Polled {
    maps: u64,
    map_updates: u64,
    plans: u64,
}

impl Polled {
    /// Nothing restored from a checkpoint counts as new.
    pub fn at_open(exec: &Executive) -> Polled {
        let map = exec
            .map()
            .ok()
            .flatten()
            .map(|m| m.counters())
            .unwrap_or_default();
        Polled {
            maps: exec.vision_counters().map_or(0, |c| c.maps),
            map_updates: map.map_updates,
            plans: map.plans,
        }
    }
}

/// Seconds to integer nanoseconds (outputs' stamps).
fn to_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// Where and how big the 2.5-D cost grid is (`cotrate_poll_costmap`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct CotrateGrid {
    /// Time of the latest planning cycle (ns): the map as of it (a re-cut that found no
    /// ground keeps the previous layers).
    pub stamp_ns: i64,
    /// Cells along x (columns) and y (rows).
    pub width: u32,
    pub height: u32,
    /// `odom` position of the grid's minimum corner (m).
    pub origin_x: f64,
    pub origin_y: f64,
    /// Cell side (m).
    pub resolution: f64,
}

/// Write `v` through `p`, NULL refused.
///
/// # Safety
/// `p` is NULL or writable.
unsafe fn put<T>(p: *mut T, arg: &'static str, v: T) -> Result<(), CallError> {
    // SAFETY: the caller's contract.
    match unsafe { p.as_mut() } {
        Some(p) => {
            *p = v;
            Ok(())
        }
        None => Err(CallError::Null { arg }),
    }
}

/// The first `needed` of `cap` writable values at `p` as a slice (`p` may be NULL when
/// nothing is needed), or the error saying `needed`.
///
/// # Safety
/// `p` is NULL or points to `cap` writable values.
unsafe fn out_slice<'a, T>(
    p: *mut T,
    cap: usize,
    needed: usize,
    what: &'static str,
) -> Result<&'a mut [T], CallError> {
    if cap < needed {
        return Err(CallError::BufferTooSmall { what, cap, needed });
    }
    if needed == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(CallError::Null { arg: what });
    }
    // SAFETY: non-NULL, `cap >= needed` writable values (the caller's contract).
    Ok(unsafe { std::slice::from_raw_parts_mut(p, needed) })
}

/// The latest traversability map of the vision group: `*width` x `*height` values on the
/// label grid, row-major, in [0, 1] (NaN: not predicted), into `values` (`cap` floats), and
/// the stamp of its camera frame. 1 new, 0 nothing new, negative on error.
///
/// # Safety
/// As `cotrate_push`; `stamp_ns`, `width`, `height` are writable, `values` points to `cap`
/// writable floats.
#[no_mangle]
pub unsafe extern "C" fn cotrate_poll_traversability(
    core: *mut CotrateCore,
    stamp_ns: *mut i64,
    values: *mut f32,
    cap: usize,
    width: *mut u32,
    height: *mut u32,
) -> i32 {
    with_core(core, |c| {
        let maps = c.exec.vision_counters().map(|v| v.maps);
        let why = "open with a backbone_model and a profile [camera]";
        maps.ok_or(CallError::NoStage {
            stage: "vision",
            why,
        })?;
        // Deterministic mode waits for the perception lane; live mode answers "nothing new"
        // while it is busy.
        let Some(v) = c.exec.vision_view()? else {
            return Ok(0);
        };
        let maps = v.counters().maps;
        if maps == c.polled.maps {
            return Ok(0);
        }
        let Some(map) = v.last_map() else {
            return Ok(0);
        };
        let [h, w] = map.size;
        // SAFETY: the caller's contract on every pointer.
        unsafe {
            put(width, "width", w as u32)?;
            put(height, "height", h as u32)?;
            out_slice(values, cap, w * h, "values")?.copy_from_slice(&map.values);
            put(stamp_ns, "stamp_ns", map.stamp_ns as i64)?;
        }
        c.polled.maps = maps;
        Ok(1)
    })
}

/// The latest 2.5-D cost grid: `grid->width * grid->height` cells, row-major from the minimum
/// corner, into `cells` (`cap` bytes), as `/cotrate/costmap` publishes them: -1 unknown,
/// 100 an obstacle (a step over the planner's limit), else `round(99 (1 - T))`. 1 new, 0
/// nothing new, negative on error (`COTRATE_E_NO_STAGE` without a `[lidar]`).
///
/// # Safety
/// As `cotrate_push`; `grid` is writable, `cells` points to `cap` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn cotrate_poll_costmap(
    core: *mut CotrateCore,
    grid: *mut CotrateGrid,
    cells: *mut i8,
    cap: usize,
) -> i32 {
    with_core(core, |c| {
        let (true, Some(cost)) = (c.exec.has_map(), c.cost.as_mut()) else {
            return Err(CallError::NoStage {
                stage: "LiDAR map",
                why: "the profile has no [lidar]",
            });
        };
        let Some(map) = c.exec.map_view()? else {
            return Ok(0);
        };
        let updates = map.counters().map_updates;
        if updates == c.polled.map_updates {
            return Ok(0);
        }
        // The map as of the latest planning cycle (a failed re-cut keeps the layers).
        let rate = c.exec.profile().window.base_rate_hz;
        let period = RATE_GROUPS[PLANNING].period_cycles(rate);
        let last = c.exec.cycle_index().saturating_sub(1) / period * period;
        let t = c.exec.cycle_time(last).unwrap_or(f64::NAN);
        let e = map.elevation();
        let n = e.cells();
        let [ox, oy] = e.origin_m();
        let info = CotrateGrid {
            stamp_ns: to_ns(t),
            width: n as u32,
            height: n as u32,
            origin_x: ox,
            origin_y: oy,
            resolution: e.resolution(),
        };
        // SAFETY: the caller's contract on both pointers.
        unsafe {
            put(grid, "grid", info)?;
            let out = out_slice(cells, cap, n * n, "cells")?;
            for (dst, v) in out.iter_mut().zip(costmap_cells(e, cost)) {
                *dst = v;
            }
        }
        c.polled.map_updates = updates;
        Ok(1)
    })
}

/// The latest planned path: `*n_points` cell centres `x y` (m, `odom`), start to goal, into
/// `xy` (`cap_points` pairs), and the time it was planned. 1 after a new planning cycle with
/// a goal (`*n_points` is 0 when it found no path: goal outside the map, unreachable, no
/// pose), 0 nothing new, negative on error (`COTRATE_E_NO_STAGE` without a `[lidar]`).
///
/// # Safety
/// As `cotrate_push`; `stamp_ns` and `n_points` are writable, `xy` points to
/// `2 * cap_points` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn cotrate_poll_path(
    core: *mut CotrateCore,
    stamp_ns: *mut i64,
    xy: *mut f64,
    cap_points: usize,
    n_points: *mut usize,
) -> i32 {
    with_core(core, |c| {
        if !c.exec.has_map() {
            return Err(CallError::NoStage {
                stage: "planner",
                why: "the profile has no [lidar]",
            });
        }
        let Some(map) = c.exec.map_view()? else {
            return Ok(0);
        };
        let plans = map.counters().plans;
        if plans == c.polled.plans {
            return Ok(0);
        }
        let path = map.path();
        let grid = map.elevation().grid();
        // SAFETY: the caller's contract on every pointer.
        unsafe {
            put(n_points, "n_points", path.len())?;
            let cap = cap_points.saturating_mul(2);
            let out = out_slice(xy, cap, 2 * path.len(), "xy")?;
            for (dst, &cell) in out.chunks_exact_mut(2).zip(path) {
                dst.copy_from_slice(&grid.center_of(cell));
            }
            put(stamp_ns, "stamp_ns", to_ns(map.last_plan_t()))?;
        }
        c.polled.plans = plans;
        Ok(1)
    })
}

/// Bytes of `cotrate_digest`'s text with its NUL.
pub const COTRATE_DIGEST_LEN: usize = 17;

/// The run's output digest so far (scores, traversability maps, 2.5-D maps, paths and
/// counters; the `digest` of `cotrate run`'s JSON) as NUL-terminated hex into `out`
/// (`out_len` >= `COTRATE_DIGEST_LEN`). Allocates (a short string): not for the cycle loop.
///
/// # Safety
/// As `cotrate_push`; `out` points to `out_len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn cotrate_digest(
    core: *mut CotrateCore,
    out: *mut c_char,
    out_len: usize,
) -> i32 {
    with_core(core, |c| {
        let hex = c.exec.digest_hex();
        // SAFETY: the caller's contract.
        let buf = unsafe { out_slice(out.cast::<u8>(), out_len, hex.len() + 1, "out")? };
        write_message(buf, &hex);
        Ok(COTRATE_OK)
    })
}
