//! `run --map-png` and the demo's `map.png`: the final 2.5-D map of a replay with the last
//! planned path, drawn from [`RunReport::final_map`] (the engine keeps the map; the
//! picture is the CLI's).

use std::path::Path;

use cotrate_runtime::replay::RunReport;
use cotrate_runtime::RuntimeError;

/// Writes `png` when the report holds a final map (a `[lidar]` profile replayed with
/// `RunOptions::keep_map`); `Ok(false)` without one.
pub fn write_final_map(
    png: &Path,
    profile_name: &str,
    log: &Path,
    report: &RunReport,
) -> Result<bool, RuntimeError> {
    let Some(map) = &report.final_map else {
        return Ok(false);
    };
    let title = format!("{profile_name}: 2.5-D map, {}", log.display());
    crate::eval::plot::map_png(png, &title, &map.elevation, std::slice::from_ref(&map.path))?;
    Ok(true)
}
