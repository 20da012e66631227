//! File access for the CLI: the file-system `Loader`, atomic writes, and collecting `.fsa` paths.

use crate::source::Loader;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Loads `use`d files and model data relative to the importing file.
#[derive(Debug, Default)]
pub struct FsLoader;

impl Loader for FsLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let base = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let full = base.join(path);
        let name = normalize(&full);
        std::fs::read_to_string(&full)
            .map(|text| (name, text))
            .map_err(|e| format!("cannot read `{}`: {}", full.display(), e))
    }
}

/// `a/./b/../c` → `a/c`, keeping the path relative so diagnostics show what the user typed.
fn normalize(path: &Path) -> String {
    let mut parts: Vec<std::path::Component> = Vec::new();
    for c in path.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir
                if matches!(parts.last(), Some(std::path::Component::Normal(_))) =>
            {
                parts.pop();
            }
            other => parts.push(other),
        }
    }
    let res: PathBuf = parts.iter().collect();
    res.to_string_lossy().into_owned()
}

/// Writes `contents` to `path` through a temporary file in the same directory
/// and a rename, so an interrupted write never leaves a half-written file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{}.fsac-tmp-{}", file_name, std::process::id()));
    let res = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(contents)?;
        file.sync_all()?;
        drop(file);
        // Keep the permissions of the file being replaced.
        if let Ok(meta) = std::fs::metadata(path) {
            std::fs::set_permissions(&tmp, meta.permissions())?;
        }
        std::fs::rename(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Expands directories into the `.fsa` files under them (sorted), keeps files as given.
pub fn collect_fsa_files(paths: &[PathBuf]) -> std::io::Result<Vec<PathBuf>> {
    let mut res = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found = Vec::new();
            walk(path, &mut found)?;
            found.sort();
            res.extend(found);
        } else {
            res.push(path.clone());
        }
    }
    Ok(res)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            walk(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "fsa") {
            out.push(path);
        }
    }
    Ok(())
}
