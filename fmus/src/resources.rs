//! Files the FMUs read through `fmuResourceLocation`: the presets and the aerodynamic tables
//! that fmu-build copies into each FMU's `resources/` folder.

use multirotor::Preset;
use std::path::Path;

/// Folder of the presets inside `resources/`.
pub const PRESET_DIR: &str = "presets";

/// A preset by name (`resources/presets/<name>.toml`), by path, or (without a resource
/// folder, e.g. in process) from the copies embedded in the library.
pub fn load_preset(name: &str, resource_dir: Option<&Path>) -> Result<Preset, String> {
    if let Some(dir) = resource_dir {
        let file = dir.join(PRESET_DIR).join(format!("{name}.toml"));
        if file.is_file() {
            return Preset::from_file(&file)
                .map_err(|e| format!("parameter `preset` = {name:?}: {e}"));
        }
    }
    Preset::load(name).map_err(|e| format!("parameter `preset` = {name:?}: {e}"))
}

/// The path of a shipped aerodynamic table inside `resources/` when it is there; the name
/// unchanged otherwise (a user path, or the embedded copy).
pub fn resolve_aero_table(name: &str, resource_dir: Option<&Path>) -> String {
    if let Some(dir) = resource_dir {
        let file = dir
            .join(PRESET_DIR)
            .join("aero")
            .join(format!("{name}.csv"));
        if file.is_file() {
            return file.display().to_string();
        }
    }
    name.to_string()
}
