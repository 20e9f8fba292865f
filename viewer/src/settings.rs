//! Settings that persist between runs (through eframe's storage), kept apart from runtime state.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::camera::OrbitCamera;
use crate::colormap::ColorMap;

/// Key under which eframe stores [`Settings`].
pub const STORAGE_KEY: &str = "hymesh-viewer/settings";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub camera: OrbitCamera,
    /// Playback speed factor.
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
        let mut s = Settings { speed: 2.5, colormap: ColorMap::Turbo, wireframe: true, ..Default::default() };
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
        assert_eq!(s.speed, crate::playback::SPEED_RANGE.1);
        assert_eq!(s.camera, OrbitCamera::default());
        st.0.insert(STORAGE_KEY.into(), "not ron at all".into());
        assert_eq!(Settings::from_storage(Some(&st)), Settings::default());
    }
}
