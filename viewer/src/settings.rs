//! Settings that persist between runs (through eframe's storage), kept apart from runtime state.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::camera::OrbitCamera;
use crate::colormap::ColorMap;

/// Key under which eframe stores [`Settings`].
pub const STORAGE_KEY: &str = "hymesh-viewer/settings";

/// Most recent files kept.
pub const RECENT_MAX: usize = 8;

/// What the 3D view compares.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Compare {
    /// The decoded mesh (with the heatmap).
    #[default]
    Decoded,
    /// The original in its place (A/B: toggle with the decoded one).
    Original,
    /// Decoded on the left, original on the right, one camera for both.
    Split,
    /// The original's edges over the decoded mesh.
    Ghost,
}

impl Compare {
    pub const ALL: [Compare; 4] = [Compare::Decoded, Compare::Original, Compare::Split, Compare::Ghost];

    pub fn name(self) -> &'static str {
        match self {
            Compare::Decoded => "decoded",
            Compare::Original => "original",
            Compare::Split => "split",
            Compare::Ghost => "ghost",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub camera: OrbitCamera,
    /// Playback speed factor. Not saved: a speed left at 0.25× in one session would surprise the
    /// next one, so every session starts at 1×.
    #[serde(skip, default = "unit_speed")]
    pub speed: f64,
    pub looping: bool,
    pub colormap: ColorMap,
    pub heatmap: bool,
    pub wireframe: bool,
    pub highlight: bool,
    /// Fraction of T above which vertices are highlighted.
    pub highlight_fraction: f32,
    /// The stream the camera was last used on: reopening it keeps the camera, another one is framed.
    pub last_file: Option<PathBuf>,
    /// Streams and originals opened, most recent first.
    pub recent: Vec<PathBuf>,
    pub compare: Compare,
    /// The camera follows the mesh's centre as it moves.
    pub follow: bool,
    pub flat: bool,
    /// The ground grid and axis gizmo.
    pub grid: bool,
    pub side_panel: bool,
}

fn unit_speed() -> f64 {
    1.0
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            camera: OrbitCamera::default(),
            speed: 1.0,
            looping: true,
            colormap: ColorMap::Viridis,
            heatmap: true,
            wireframe: false,
            highlight: false,
            highlight_fraction: 0.75,
            last_file: None,
            recent: Vec::new(),
            compare: Compare::Decoded,
            follow: false,
            flat: false,
            grid: true,
            side_panel: true,
        }
    }
}

impl Settings {
    /// Reads settings from their RON text (eframe's storage format); defaults for anything missing
    /// or unreadable.
    pub fn from_storage(storage: Option<&dyn eframe::Storage>) -> Settings {
        storage.and_then(|s| eframe::get_value::<Settings>(s, STORAGE_KEY)).unwrap_or_default().sanitized()
    }

    pub fn save(&self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, STORAGE_KEY, self);
    }

    /// Puts `path` first in the recent files.
    pub fn remember(&mut self, path: &std::path::Path) {
        self.recent.retain(|p| p != path);
        self.recent.insert(0, path.to_path_buf());
        self.recent.truncate(RECENT_MAX);
    }

    /// Values within their ranges.
    pub fn sanitized(mut self) -> Settings {
        let d = Settings::default();
        if !(self.speed.is_finite() && self.speed > 0.0) {
            self.speed = d.speed;
        }
        self.speed = self.speed.clamp(crate::playback::SPEED_RANGE.0, crate::playback::SPEED_RANGE.1);
        if !self.highlight_fraction.is_finite() {
            self.highlight_fraction = d.highlight_fraction;
        }
        self.highlight_fraction = self.highlight_fraction.clamp(0.0, 1.0);
        self.recent.truncate(RECENT_MAX);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[derive(Default)]
    struct MemStorage(HashMap<String, String>);
    impl eframe::Storage for MemStorage {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_owned(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }

    #[test]
    fn settings_round_trip_through_storage() {
        let mut s =
            Settings { compare: Compare::Split, colormap: ColorMap::Turbo, wireframe: true, ..Default::default() };
        s.remember("/tmp/b.hym".as_ref());
        s.camera.yaw = 1.25;
        s.camera.distance = 7.0;
        s.last_file = Some("/tmp/a.hym".into());
        let mut st = MemStorage::default();
        s.save(&mut st);
        assert!(st.0.contains_key(STORAGE_KEY));
        assert_eq!(Settings::from_storage(Some(&st)), s);
        // Nothing stored: defaults.
        assert_eq!(Settings::from_storage(Some(&MemStorage::default())), Settings::default());
        assert_eq!(Settings::from_storage(None), Settings::default());
    }

    #[test]
    fn missing_and_bad_fields_fall_back_to_defaults() {
        let mut st = MemStorage::default();
        st.0.insert(STORAGE_KEY.into(), "(speed: 1000.0, colormap: Turbo)".into());
        let s = Settings::from_storage(Some(&st));
        assert_eq!(s.colormap, ColorMap::Turbo);
        assert_eq!(s.speed, 1.0, "the speed is not restored");
        assert_eq!(s.camera, OrbitCamera::default());
        st.0.insert(STORAGE_KEY.into(), "not ron at all".into());
        assert_eq!(Settings::from_storage(Some(&st)), Settings::default());
    }

    #[test]
    fn a_slow_speed_is_not_restored_and_recent_files_are_kept_in_order() {
        let mut s = Settings { speed: 0.25, ..Default::default() };
        for i in 0..12 {
            s.remember(format!("/tmp/{i}.hym").as_ref());
        }
        s.remember("/tmp/3.hym".as_ref());
        let mut st = MemStorage::default();
        s.save(&mut st);
        let back = Settings::from_storage(Some(&st));
        assert_eq!(back.speed, 1.0);
        assert_eq!(back.recent.len(), RECENT_MAX);
        assert_eq!(back.recent[0], PathBuf::from("/tmp/3.hym"));
        assert_eq!(back.recent[1], PathBuf::from("/tmp/11.hym"));
        st.0.insert(STORAGE_KEY.into(), "not ron at all".into());
        assert_eq!(Settings::from_storage(Some(&st)), Settings::default());
    }
}
