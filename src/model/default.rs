//! Which model is used when none is named: `$IMLOVE_MODEL`, else the shipped default model in
//! the repo's `models/` folder.

use std::path::{Path, PathBuf};

/// The model used when `--model` is not given.
pub const DEFAULT_MODEL: &str = "imlove-kitchen-i6";

/// `$IMLOVE_MODEL`, else `models/<DEFAULT_MODEL>` beside the binary's repo (up to four folders
/// above the executable), else in the working directory.
pub fn default_model_dir() -> PathBuf {
    let exe = std::env::current_exe().ok();
    default_model_dir_from(exe.as_deref())
}

/// [`default_model_dir`] with other files to look above than the executable, in order (the
/// Python package's: its extension module, then the repo it was built in): `$IMLOVE_MODEL`, else
/// `models/<DEFAULT_MODEL>` in one of the four folders above the first anchor that has one, else
/// in the working directory.
pub fn default_model_dir_from<'a>(anchors: impl IntoIterator<Item = &'a Path>) -> PathBuf {
    if let Some(p) = std::env::var_os("IMLOVE_MODEL") {
        return PathBuf::from(p);
    }
    for anchor in anchors {
        for a in anchor.ancestors().skip(1).take(4) {
            let m = a.join("models").join(DEFAULT_MODEL);
            if m.join("manifest.json").is_file() {
                return m;
            }
        }
    }
    PathBuf::from("models").join(DEFAULT_MODEL)
}
