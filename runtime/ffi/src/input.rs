//! The inputs beyond scalar samples: camera images, LiDAR clouds, odometry poses, the goal,
//! and the nanosecond variants of `cotrate_push` / `cotrate_advance`.
//!
//! Stamps: a scalar message's integer nanoseconds become seconds as `cotrate run` makes
//! them (`ns as f64 * 1e-9`); a pose's or a cloud's are split into the ROS header's
//! `(sec, nanosec)` and converted as `cotrate run` converts that header
//! (`cotrate_adapters::bulk_reader::stamp_s`); an image keeps its nanoseconds. So the same
//! integers give the same bits as a replay of the log, whatever the host's arithmetic.
//!
//! Bulk inputs run no cycle: they are queued for the next cycles, as `cotrate run` feeds a
//! log's bulk messages before advancing to the next scalar message.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use cotrate_adapters::bulk_reader;
use cotrate_adapters::ros2_msgs::{Header, Time};

use crate::image::HostImage;
use crate::status::{CallError, COTRATE_OK};
use crate::{with_core, CotrateCore};

/// Seconds of a scalar message stamped `ns`, as `cotrate run` computes them.
fn scalar_s(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

/// Seconds of a bulk message whose header is stamped `ns`, as `cotrate run` computes them.
fn header_s(what: &'static str, ns: i64) -> Result<f64, CallError> {
    let unsigned = u64::try_from(ns).map_err(|_| CallError::Stamp { what, stamp_ns: ns })?;
    let header = Header {
        stamp: Time::from_ns(unsigned),
        frame_id: String::new(),
    };
    Ok(bulk_reader::stamp_s(&header, unsigned))
}

/// `v`, or the error that the core has no `stage` (`why`: what it takes).
fn need<T>(stage: &'static str, why: &'static str, v: Option<T>) -> Result<T, CallError> {
    v.ok_or(CallError::NoStage { stage, why })
}

/// `cotrate_push` with the message's stamp in integer nanoseconds (converted as
/// `cotrate run` does). 0 or a negative error code (the sample is not queued).
///
/// # Safety
/// `core` is NULL or a live pointer from `cotrate_open*`, not used by another thread now.
#[no_mangle]
pub unsafe extern "C" fn cotrate_push_ns(
    core: *mut CotrateCore,
    channel: u32,
    stamp_ns: i64,
    value: f64,
) -> i32 {
    with_core(core, |c| {
        c.push(channel, scalar_s(stamp_ns), value)
            .map(|()| COTRATE_OK)
    })
}

/// `cotrate_advance` to `now_ns` integer nanoseconds (converted as `cotrate run` does).
///
/// # Safety
/// As [`cotrate_push_ns`].
#[no_mangle]
pub unsafe extern "C" fn cotrate_advance_ns(core: *mut CotrateCore, now_ns: i64) -> i32 {
    with_core(core, |c| {
        c.exec.advance_to(scalar_s(now_ns))?;
        Ok(COTRATE_OK)
    })
}

/// Queue a camera frame stamped `stamp_ns` for the vision group: `width` x `height` pixels
/// (at most the profile camera's), rows `stride` bytes apart in `encoding`
/// (`COTRATE_ENCODING_*`), `len` bytes at `data`. It is converted to rgb8 at once (the host
/// may reuse `data` after the call); a frame still queued is replaced (counted). 0 or a
/// negative error code: `COTRATE_E_NO_STAGE` without vision, `COTRATE_E_ENCODING`,
/// `COTRATE_E_IMAGE_SIZE`, `COTRATE_E_IMAGE_LAYOUT`, `COTRATE_E_STAMP`, `COTRATE_E_NULL`.
///
/// # Safety
/// As [`cotrate_push_ns`]; `data` points to `len` readable bytes.
#[no_mangle]
#[allow(clippy::too_many_arguments)] // the C signature: one argument per image property
pub unsafe extern "C" fn cotrate_push_image(
    core: *mut CotrateCore,
    stamp_ns: i64,
    width: u32,
    height: u32,
    stride: usize,
    encoding: u32,
    data: *const u8,
    len: usize,
) -> i32 {
    with_core(core, |c| {
        if data.is_null() {
            return Err(CallError::Null { arg: "data" });
        }
        let ns = u64::try_from(stamp_ns).map_err(|_| CallError::Stamp {
            what: "image",
            stamp_ns,
        })?;
        let why = "open with a backbone_model and a profile [camera]";
        let frame = need("vision", why, c.frame.as_mut())?;
        // SAFETY: non-NULL, `len` readable bytes (the caller's contract).
        let data = unsafe { std::slice::from_raw_parts(data, len) };
        let img = HostImage {
            width,
            height,
            stride,
            encoding,
            data,
        };
        let (rgb, frame_id) = frame.convert(&img)?;
        let (w, h) = (width as usize, height as usize);
        if !c.exec.push_image(ns, frame_id, w, h, rgb)? {
            // Live mode: every frame buffer is still with the perception lane.
            return Err(CallError::QueueFull { what: "image" });
        }
        Ok(COTRATE_OK)
    })
}

/// Queue a LiDAR cloud stamped `stamp_ns`: `count` points, `xyz` holding `x y z` triples
/// (m, the profile's LiDAR frame). Non-finite points are skipped and points over
/// `[map] max_points_per_cloud` dropped, both counted, as `cotrate run` does; more clouds
/// than the LiDAR cycle takes are dropped and counted by the map lane. 0 or a negative error
/// code: `COTRATE_E_NO_STAGE` without a `[lidar]`, `COTRATE_E_QUEUE_FULL` (live mode: every
/// cloud buffer is still with the map lane; the cloud is dropped).
///
/// # Safety
/// As [`cotrate_push_ns`]; `xyz` points to `3 * count` readable floats (may be NULL when
/// `count` is 0).
#[no_mangle]
pub unsafe extern "C" fn cotrate_push_cloud(
    core: *mut CotrateCore,
    stamp_ns: i64,
    xyz: *const f32,
    count: usize,
) -> i32 {
    with_core(core, |c| {
        if xyz.is_null() && count > 0 {
            return Err(CallError::Null { arg: "xyz" });
        }
        let t = header_s("cloud", stamp_ns)?;
        need(
            "LiDAR map",
            "the profile has no [lidar]",
            c.exec.has_map().then_some(()),
        )?;
        let points: &[[f32; 3]] = if count == 0 {
            &[]
        } else {
            // SAFETY: non-NULL, `3 * count` readable floats (the caller's contract); `[f32; 3]`
            // has the alignment of `f32`.
            unsafe { std::slice::from_raw_parts(xyz.cast::<[f32; 3]>(), count) }
        };
        if !c.exec.push_points(t, points)? {
            return Err(CallError::QueueFull { what: "cloud" });
        }
        Ok(COTRATE_OK)
    })
}

/// Record the odometry pose `odom <- base_link` stamped `stamp_ns`: `position` x y z (m)
/// and `quaternion_xyzw` (normalised by the core, as `cotrate run` does). 0 or a negative
/// error code: `COTRATE_E_NO_STAGE` without a `[pose]`, `COTRATE_E_NOT_FINITE` (a zero
/// quaternion included), `COTRATE_E_TIME_BACKWARDS` (not after the previous pose).
///
/// # Safety
/// As [`cotrate_push_ns`]; `position` points to 3 and `quaternion_xyzw` to 4 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn cotrate_push_pose(
    core: *mut CotrateCore,
    stamp_ns: i64,
    position: *const f64,
    quaternion_xyzw: *const f64,
) -> i32 {
    with_core(core, |c| {
        if position.is_null() {
            return Err(CallError::Null { arg: "position" });
        }
        if quaternion_xyzw.is_null() {
            return Err(CallError::Null {
                arg: "quaternion_xyzw",
            });
        }
        // SAFETY: non-NULL, 3 and 4 readable doubles (the caller's contract).
        let (p, q) = unsafe {
            (
                position.cast::<[f64; 3]>().read_unaligned(),
                quaternion_xyzw.cast::<[f64; 4]>().read_unaligned(),
            )
        };
        let t = header_s("pose", stamp_ns)?;
        need(
            "pose buffer",
            "the profile has no [pose]",
            c.exec.profile().pose.as_ref(),
        )?;
        let pose = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])),
        );
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(pose.translation.vector.as_slice()) || !finite(pose.rotation.coords.as_slice()) {
            return Err(CallError::NotFinite { what: "pose" });
        }
        if !c.exec.push_pose(t, &pose)? {
            return Err(CallError::PoseBackwards { t });
        }
        Ok(COTRATE_OK)
    })
}

/// Set the planning goal (m, `odom`); the planning group plans to it from its next cycle.
/// 0 or a negative error code: `COTRATE_E_NO_STAGE` without a `[lidar]`,
/// `COTRATE_E_NOT_FINITE`.
///
/// # Safety
/// As [`cotrate_push_ns`].
#[no_mangle]
pub unsafe extern "C" fn cotrate_set_goal(core: *mut CotrateCore, x: f64, y: f64) -> i32 {
    with_core(core, |c| {
        if !(x.is_finite() && y.is_finite()) {
            return Err(CallError::NotFinite { what: "goal" });
        }
        need(
            "planner",
            "the profile has no [lidar]",
            c.exec.has_map().then_some(()),
        )?;
        c.exec.set_goal(Some([x, y]))?;
        Ok(COTRATE_OK)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integer stamps give the bits of the replay's two conversions.
    #[test]
    fn stamps_convert_as_cotrate_run() {
        for ns in [
            0i64,
            1,
            999_999_999,
            1_000_000_000,
            1_700_000_000_123_456_789,
        ] {
            let header = Header {
                stamp: Time {
                    sec: (ns / 1_000_000_000) as i32,
                    nanosec: (ns % 1_000_000_000) as u32,
                },
                frame_id: "odom".into(),
            };
            let expected = bulk_reader::stamp_s(&header, ns as u64);
            assert_eq!(header_s("pose", ns).unwrap().to_bits(), expected.to_bits());
            assert_eq!(scalar_s(ns).to_bits(), (ns as u64 as f64 * 1e-9).to_bits());
        }
        assert!(matches!(header_s("pose", -1), Err(CallError::Stamp { .. })));
    }
}
