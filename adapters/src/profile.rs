//! Robot profiles: load a bundled profile by name or a TOML file by path, parse it with
//! `deny_unknown_fields` (the structs live in [`cotrate_core::profile`]) and validate it once.
//!
//! Bundled profiles ship in `profiles/*.toml` and are compiled in with `include_str!`, so the
//! binary works from any directory.
//!
//! ```
//! let p = cotrate_adapters::profile::load_profile("jackal").unwrap();
//! assert_eq!(p.s(), 9);
//! ```

use std::path::Path;

pub use cotrate_core::profile::Profile;

use crate::AdapterError;

/// Bundled profiles: (name, TOML text). The name is also the file stem in `profiles/`.
const BUNDLED: &[(&str, &str)] = &[
    (
        "husky-borealtc",
        include_str!("../../profiles/husky-borealtc.toml"),
    ),
    ("jackal", include_str!("../../profiles/jackal.toml")),
    ("spot", include_str!("../../profiles/spot.toml")),
    ("husky", include_str!("../../profiles/husky.toml")),
    ("spot-sim", include_str!("../../profiles/spot-sim.toml")),
    ("husky-sim", include_str!("../../profiles/husky-sim.toml")),
];

const NAMES: &[&str] = &[
    "husky-borealtc",
    "jackal",
    "spot",
    "husky",
    "spot-sim",
    "husky-sim",
];

/// Names accepted by [`load_profile`] without a path.
pub fn bundled_profile_names() -> &'static [&'static str] {
    NAMES
}

/// The TOML text of a bundled profile.
pub fn bundled_profile_text(name: &str) -> Option<&'static str> {
    BUNDLED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Load a profile: a bundled name (`jackal`) or a path to a TOML file. A string ending in
/// `.toml` or containing a path separator is always taken as a path.
pub fn load_profile(name_or_path: &str) -> Result<Profile, AdapterError> {
    let looks_like_path = name_or_path.ends_with(".toml") || name_or_path.contains(['/', '\\']);
    if !looks_like_path {
        if let Some(text) = bundled_profile_text(name_or_path) {
            return parse_profile_str(text, name_or_path);
        }
    }
    let path = Path::new(name_or_path);
    if !looks_like_path && !path.is_file() {
        return Err(AdapterError::UnknownProfile {
            name: name_or_path.to_string(),
            known: NAMES.to_vec(),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|source| AdapterError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_profile_str(&text, name_or_path)
}

/// Parse and validate profile TOML text. `origin` names the text in errors (file or name).
pub fn parse_profile_str(text: &str, origin: &str) -> Result<Profile, AdapterError> {
    let profile: Profile = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(0);
        AdapterError::ProfileParse {
            origin: origin.to_string(),
            line,
            reason: e.message().replace('\n', " "),
        }
    })?;
    profile
        .validate()
        .map_err(|source| AdapterError::ProfileInvalid {
            origin: origin.to_string(),
            source,
        })?;
    Ok(profile)
}

/// 1-based line number of a byte offset (clamped to the text).
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_profile_loads_and_is_named_after_its_file() {
        for name in bundled_profile_names() {
            let p = load_profile(name).unwrap();
            assert_eq!(p.name, *name);
        }
    }

    #[test]
    fn paper_shapes() {
        let spot = load_profile("spot").unwrap();
        assert_eq!((spot.w(), spot.s()), (100, 129));
        let husky = load_profile("husky").unwrap();
        assert_eq!((husky.w(), husky.s()), (1000, 33));
        assert!(husky.channels.iter().any(|c| c.rate_hz == 1.0));
    }
}
