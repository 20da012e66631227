//! File access for the CLI: the file-system `Loader` (confined to the
//! project folder, regular files under a size cap; the folders a `project`
//! line may name, and `--project`), the guard every writing command runs
//! before its work (no output replaces an input or another output, or lands
//! on a directory or a read-only file), writes (atomic where the target is a
//! file, through where it is a device or a pipe, `-` for stdout), and
//! collecting `.fsa` paths.

use crate::source::{Loader, ProjectError};
use std::cell::RefCell;
use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// Largest spec or module read: a hand-written spec is kilobytes; a bigger
/// `.fsa` file is a mistake, and reading it would only fill memory.
pub const MAX_MODULE_BYTES: u64 = 8 << 20;
/// Largest model data file: the shipped data is 40 KiB; this leaves room for
/// real recordings while a wrong path cannot fill memory.
pub const MAX_DATA_BYTES: u64 = 64 << 20;
/// The marker of a project's top folder (its content is not read).
pub const PROJECT_MARKER: &str = "fsa.toml";
/// The marker of a repository's top folder (a folder, or a file in a worktree).
const REPOSITORY_MARKER: &str = ".git";

/// The project folder given with `--project` (canonical), for every check of this run.
static PROJECT_OVERRIDE: OnceLock<PathBuf> = OnceLock::new();

/// Sets the project folder of every check of this run (`--project DIR`);
/// says why not if DIR is not an existing folder.
pub fn set_project_override(dir: &Path) -> Result<(), String> {
    let canonical =
        std::fs::canonicalize(dir).map_err(|e| format!("--project `{}`: {e}", dir.display()))?;
    if !canonical.is_dir() {
        return Err(format!("--project `{}` is not a folder", dir.display()));
    }
    let _ = PROJECT_OVERRIDE.set(canonical);
    Ok(())
}

/// The folder a `project` line of a spec in `dir` (canonical) may not leave:
/// the nearest folder at or above it holding `fsa.toml` or `.git`, else `dir`
/// itself. So a spec cannot make `/` its project and read any file.
pub fn project_boundary(dir: &Path) -> PathBuf {
    dir.ancestors()
        .find(|d| d.join(PROJECT_MARKER).is_file() || d.join(REPOSITORY_MARKER).exists())
        .unwrap_or(dir)
        .to_path_buf()
}
/// A temporary file this much older than now is stale even if its writer's
/// pid is alive again (pids are reused); a write takes far less.
const STALE_AFTER: Duration = Duration::from_secs(10 * 60);

/// Reads a regular file of at most `limit` bytes as text; `what` names it in
/// the reason. The metadata is checked before opening: opening a FIFO would
/// block, and a device may never end. The reason does not quote the file.
pub fn read_regular(path: &Path, limit: u64, what: &str) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    check_regular(&meta, limit, what)?;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    // The file may have changed since: check what was opened, read no more than the limit.
    check_regular(&file.metadata().map_err(|e| e.to_string())?, limit, what)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(over_limit(bytes.len() as u64, limit, what));
    }
    String::from_utf8(bytes).map_err(|_| "it is not UTF-8 text".to_string())
}

fn check_regular(meta: &std::fs::Metadata, limit: u64, what: &str) -> Result<(), String> {
    if !meta.is_file() {
        return Err(format!(
            "it is not a regular file (it is {}); {what} must be a plain file",
            kind(&meta.file_type())
        ));
    }
    if meta.len() > limit {
        return Err(over_limit(meta.len(), limit, what));
    }
    Ok(())
}

fn over_limit(len: u64, limit: u64, what: &str) -> String {
    format!(
        "it is {len} bytes, over the limit of {} MiB for {what}",
        limit >> 20
    )
}

fn kind(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// Loads `use`d files and model data relative to the importing file (a
/// module not found there, from the project folder), only from inside the
/// project folder: the entry's `project` line if it has one, else the
/// nearest folder holding `fsa.toml` above the entry spec, else the entry
/// spec's folder. Records what it read (canonical paths), so `evolve` can
/// refuse to write over an input.
#[derive(Debug)]
pub struct FsLoader {
    /// The entry as the check names it (`normalize`d), so its `project`
    /// line is told from an imported file's.
    entry: String,
    /// Canonical; where modules not beside their importer are looked for.
    root: RefCell<PathBuf>,
    /// The root as a path from the entry's name (`examples/runs/..`), so a
    /// module read from the root has the name it has when read beside: one
    /// file, one module.
    root_name: RefCell<PathBuf>,
    /// Canonical; the folders reads stay inside: the root, and the entry's
    /// own folder when a `project` line moved the root away from it.
    allowed: RefCell<Vec<PathBuf>>,
    /// A `project` line set the root.
    declared: RefCell<bool>,
    read: RefCell<BTreeSet<PathBuf>>,
}

impl FsLoader {
    /// The loader of a compilation whose entry file is `entry`; its project
    /// folder is `--project`'s if the command line gave one.
    pub fn for_entry(entry: &Path) -> FsLoader {
        match PROJECT_OVERRIDE.get() {
            Some(root) => FsLoader::in_project(entry, root),
            None => FsLoader::found(entry),
        }
    }

    /// The loader of `entry` with `root` (canonical) as its project folder, as
    /// if given on the command line: its `project` line must name that
    /// folder. What `evolve` checks its output with (the spec's project).
    pub fn in_project(entry: &Path, root: &Path) -> FsLoader {
        let dir = parent_dir(entry);
        let own = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        let root_name = dir.join(crate::evolved::relative(&own, root));
        FsLoader {
            entry: normalize(entry),
            root: RefCell::new(root.to_path_buf()),
            root_name: RefCell::new(root_name),
            allowed: RefCell::new(vec![root.to_path_buf(), own]),
            declared: RefCell::new(true),
            read: RefCell::default(),
        }
    }

    /// The loader of `entry` whose project folder is found from where it is.
    fn found(entry: &Path) -> FsLoader {
        let root = project_root(entry);
        let dir = parent_dir(entry);
        let depth = std::fs::canonicalize(dir)
            .ok()
            .and_then(|d| d.strip_prefix(&root).ok().map(|r| r.components().count()))
            .unwrap_or(0);
        let mut root_name = dir.to_path_buf();
        root_name.extend(std::iter::repeat_n("..", depth));
        FsLoader {
            entry: normalize(entry),
            root: RefCell::new(root.clone()),
            root_name: RefCell::new(root_name),
            allowed: RefCell::new(vec![root]),
            declared: RefCell::new(false),
            read: RefCell::default(),
        }
    }

    /// The canonical paths of every file loaded so far.
    pub fn files_read(&self) -> Vec<PathBuf> {
        self.read.borrow().iter().cloned().collect()
    }

    /// The folder modules resolve from (after the folder beside the importer).
    pub fn root(&self) -> PathBuf {
        self.root.borrow().clone()
    }

    fn rule(&self) -> String {
        format!(
            "a spec reads only files inside its project folder `{}` (`--project`, its `project` line, or the nearest folder above the entry spec holding `{PROJECT_MARKER}`, or the entry spec's folder); move the file there, or mark the project's top folder with an empty `{PROJECT_MARKER}`",
            self.root.borrow().display()
        )
    }

    fn read_inside(&self, full: &Path, path: &str) -> Result<(String, String), String> {
        let name = normalize(full);
        if Path::new(path).is_absolute() {
            return Err(format!("`{path}` is an absolute path; {}", self.rule()));
        }
        let canonical = std::fs::canonicalize(full)
            .map_err(|e| format!("cannot read `{}`: {e}", full.display()))?;
        if !self
            .allowed
            .borrow()
            .iter()
            .any(|a| canonical.starts_with(a))
        {
            return Err(format!(
                "`{path}` is outside the project folder; {}",
                self.rule()
            ));
        }
        let (limit, what) = if full.extension().is_some_and(|e| e == "fsa") {
            (MAX_MODULE_BYTES, "a module")
        } else {
            (MAX_DATA_BYTES, "model data")
        };
        let text = read_regular(&canonical, limit, what)
            .map_err(|why| format!("cannot read `{}`: {why}", full.display()))?;
        self.read.borrow_mut().insert(canonical);
        Ok((name, text))
    }
}

/// The project folder of a spec that has no `project` line, canonical: the
/// nearest folder holding `fsa.toml` above it, else its own folder.
pub fn project_root(spec: &Path) -> PathBuf {
    let dir = parent_dir(spec);
    let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    dir.ancestors()
        .find(|d| d.join(PROJECT_MARKER).is_file())
        .unwrap_or(&dir)
        .to_path_buf()
}

impl Loader for FsLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let full = parent_dir(Path::new(relative_to)).join(path);
        self.read_inside(&full, path)
    }

    fn load_from_root(&self, path: &str) -> Option<Result<(String, String), String>> {
        let root = self.root();
        if !root.join(path).exists() {
            return Some(Err(format!(
                "nor `{path}` in the project folder `{}`",
                root.display()
            )));
        }
        let full = self.root_name.borrow().join(path);
        Some(self.read_inside(&full, path))
    }

    fn set_project(&self, from: &str, dir: &str) -> Result<(), ProjectError> {
        let folder = parent_dir(Path::new(from));
        let full = folder.join(dir);
        let canonical = std::fs::canonicalize(&full)
            .map_err(|e| ProjectError::Unusable(format!("`{}`: {e}", full.display())))?;
        if !canonical.is_dir() {
            return Err(ProjectError::Unusable(format!(
                "`{}` is not a folder",
                full.display()
            )));
        }
        if normalize(Path::new(from)) == self.entry && !*self.declared.borrow() {
            let own = std::fs::canonicalize(folder).unwrap_or_else(|_| folder.to_path_buf());
            let boundary = project_boundary(&own);
            if !canonical.starts_with(&boundary) {
                return Err(ProjectError::Outside(format!(
                    "`{}` is `{}`, outside `{}`; a `project` line may name only a folder inside the nearest folder at or above the spec holding `{PROJECT_MARKER}` or `{REPOSITORY_MARKER}` (else the spec's own folder), so that a spec cannot choose to read any file; to use that folder, give it on the command line: `--project {}`",
                    full.display(),
                    canonical.display(),
                    boundary.display(),
                    full.display()
                )));
            }
            *self.root.borrow_mut() = canonical.clone();
            *self.root_name.borrow_mut() = folder.join(dir);
            *self.allowed.borrow_mut() = vec![canonical, own];
            *self.declared.borrow_mut() = true;
            return Ok(());
        }
        let root = self.root();
        if canonical == root {
            Ok(())
        } else if normalize(Path::new(from)) == self.entry {
            Err(ProjectError::Mismatch(format!(
                "`{from}` names `{}` as its project folder, but the command line's `--project` is `{}`",
                canonical.display(),
                root.display()
            )))
        } else {
            Err(ProjectError::Mismatch(format!(
                "`{from}` resolves its modules from `{}`, but this check's project folder is `{}`; files checked together share one project folder",
                canonical.display(),
                root.display()
            )))
        }
    }
}

/// The folder of `path`; `.` for a bare file name.
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// `a/./b/../c` → `a/c`, keeping the path relative so diagnostics show what the user typed.
fn normalize(path: &Path) -> String {
    crate::source::lexical_path(path)
        .to_string_lossy()
        .into_owned()
}

/// Where a write to `path` lands: `path` with every symlink followed (a
/// link is kept; the file it names is replaced). A dangling link gives the
/// path it names, which the write creates.
pub fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut at = path.to_path_buf();
    // Linux gives up after 40 links too.
    for _ in 0..40 {
        match std::fs::symlink_metadata(&at) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let next = std::fs::read_link(&at)?;
                at = parent_dir(&at).join(next);
            }
            Ok(_) => return Ok(at),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(at),
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// The guard every writing command runs once it knows what it reads and
/// before it works: each of `outputs` (`-` is stdout and skipped) must land
/// (links followed, folders canonical) on neither a file of `inputs`
/// (canonical: the spec, its modules, model data, a checkpoint, statistics)
/// nor another output, nor a directory or a read-only file. The error
/// names the output and the file it would replace.
pub fn guard_writes(outputs: &[&Path], inputs: &[PathBuf]) -> Result<(), String> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for out in outputs.iter().filter(|o| o.as_os_str() != "-") {
        let at = landing(out)?;
        if inputs.contains(&at) {
            return Err(format!(
                "writing `{}` would replace `{}`, which this run reads (the spec, a module it uses, model data, a checkpoint or statistics); choose another output",
                out.display(),
                at.display()
            ));
        }
        if let Some((_, other)) = seen.iter().find(|(p, _)| *p == at) {
            return Err(format!(
                "`{}` and `{}` are the same file `{}`, which this run would write twice; choose another output",
                other.display(),
                out.display(),
                at.display()
            ));
        }
        refuse_read_only(out, &at)?;
        seen.push((at, out));
    }
    Ok(())
}

/// The canonical path a write to `path` replaces or creates: links
/// followed; for a file not there yet, its folder canonical (or, for a
/// folder not there yet, its nearest existing ancestor) and the rest. A
/// directory, or a link whose target's folder does not exist, is an error.
pub fn landing(path: &Path) -> Result<PathBuf, String> {
    let shown = path.display();
    let target = resolve_links(path).map_err(|e| format!("cannot write `{shown}`: {e}"))?;
    let linked = target != path;
    let via = if linked {
        format!(" (a link to `{}`)", target.display())
    } else {
        String::new()
    };
    match std::fs::metadata(&target) {
        Ok(meta) if meta.is_dir() => Err(format!(
            "cannot write `{shown}`{via}: it is a directory; name a file in it"
        )),
        // A device or a pipe (`/dev/stdout` may name a pipe no path reaches):
        // written through, never an input to replace.
        Ok(meta) if !meta.is_file() => Ok(std::fs::canonicalize(&target).unwrap_or(target)),
        Ok(_) => std::fs::canonicalize(&target).map_err(|e| format!("cannot write `{shown}`: {e}")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let name = target
                .file_name()
                .ok_or_else(|| format!("cannot write `{shown}`: it names no file"))?;
            let dir = parent_dir(&target);
            match std::fs::canonicalize(dir) {
                Ok(d) if d.is_dir() => Ok(d.join(name)),
                Ok(_) => Err(format!(
                    "cannot write `{shown}`{via}: `{}` is not a folder",
                    dir.display()
                )),
                Err(_) if linked => Err(format!(
                    "cannot write `{shown}`{via}: the folder `{}` does not exist",
                    dir.display()
                )),
                // A folder the command will create: no input can be there.
                Err(_) => {
                    let mut rest = vec![name.to_os_string()];
                    let mut at = dir;
                    loop {
                        if let Ok(d) = std::fs::canonicalize(at) {
                            return Ok(rest.iter().rev().fold(d, |p, c| p.join(c)));
                        }
                        let Some(n) = at.file_name() else {
                            return Ok(path.to_path_buf());
                        };
                        rest.push(n.to_os_string());
                        at = parent_dir(at);
                    }
                }
            }
        }
        Err(e) => Err(format!("cannot write `{shown}`{via}: {e}")),
    }
}

/// A regular file with no write permission (for anyone), or one this
/// process may not open for writing (another user's), is not replaced: the
/// rename would succeed where the folder is writable, taking the file from
/// its owner.
pub fn refuse_read_only(shown: &Path, at: &Path) -> Result<(), String> {
    let Ok(meta) = std::fs::metadata(at) else {
        return Ok(());
    };
    if !meta.is_file() {
        return Ok(());
    }
    let denied = meta.permissions().readonly()
        || matches!(
            std::fs::OpenOptions::new().write(true).open(at),
            Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied
        );
    if denied {
        return Err(format!(
            "`{}` is read-only (or not this user's to write); fsac does not replace it: make it writable first, or write elsewhere",
            shown.display()
        ));
    }
    Ok(())
}

/// Checks that a file can be created beside where a write to `path` lands
/// (what `write_atomic` does first), by creating and removing its temporary:
/// a folder that exists but is not writable is found before a long run.
pub fn probe_write(path: &Path) -> Result<(), String> {
    if path.as_os_str() == "-" {
        return Ok(());
    }
    let at = landing(path)?;
    if std::fs::metadata(&at).is_ok_and(|m| !m.is_file()) {
        // A device or a pipe: written through, nothing is created.
        return Ok(());
    }
    let name = at
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = parent_dir(&at).join(format!(".{name}.fsac-tmp-{}", std::process::id()));
    std::fs::File::create(&tmp)
        .map(|_| ())
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// Writes `contents` to `path`: `-` is stdout; a device or a pipe (after
/// links) is written through, since there is nothing to replace; a file is
/// replaced through a temporary file in its folder and a rename (keeping
/// its permissions), so an interrupted write never leaves half a file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(contents))
}

/// Standard output as a writer, through `out::bytes` (a closed pipe ends
/// the command quietly).
struct Stdout;

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        super::out::bytes(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// [`write_atomic`] with the contents written by `write` as they are made
/// (buffered), so output larger than memory never has to be held whole.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if path.as_os_str() == "-" {
        let mut out = std::io::BufWriter::with_capacity(1 << 16, Stdout);
        write(&mut out)?;
        return out.flush();
    }
    let target = resolve_links(path)?;
    let permissions = match std::fs::metadata(&target) {
        Ok(meta) if meta.is_dir() => {
            return Err(std::io::Error::other("it is a directory"));
        }
        Ok(meta) if !meta.is_file() => {
            let file = std::fs::OpenOptions::new().write(true).open(&target)?;
            let mut file = std::io::BufWriter::with_capacity(1 << 16, file);
            write(&mut file)?;
            return file.flush();
        }
        Ok(meta) => Some(meta.permissions()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e),
    };
    let dir = parent_dir(&target).to_path_buf();
    let file_name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let prefix = format!(".{file_name}.fsac-tmp-");
    remove_stale_temporaries(&dir, &prefix);
    let tmp = dir.join(format!("{prefix}{}", std::process::id()));
    let res = (|| {
        let mut file = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&tmp)?);
        write(&mut file)?;
        let file = file.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        if let Some(p) = permissions {
            std::fs::set_permissions(&tmp, p)?;
        }
        std::fs::rename(&tmp, &target)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Removes the temporaries (`<prefix><pid>`) that a killed writer of the same
/// target left: those whose pid is not running (on Linux, no `/proc/PID`),
/// or older than `STALE_AFTER`. Best effort: a failure here never stops the write.
fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let own = std::process::id();
    let proc_known = Path::new("/proc/self").exists();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid == own {
            continue;
        }
        let dead = proc_known && !Path::new("/proc").join(pid.to_string()).exists();
        let old = entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > STALE_AFTER);
        if dead || old {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Expands directories into the `.fsa` files under them (sorted), keeps files
/// as given; each file once (by canonical path). Symlinked directories inside
/// a tree are not entered (a link may lead out of the tree or into a loop);
/// a symlinked `.fsa` file is kept, and written through its link.
pub fn collect_fsa_files(paths: &[PathBuf]) -> std::io::Result<Vec<PathBuf>> {
    let mut res = Vec::new();
    let mut seen = BTreeSet::new();
    for path in paths {
        let mut found = Vec::new();
        if path.is_dir() {
            walk(path, &mut found)?;
            found.sort();
        } else {
            found.push(path.clone());
        }
        for file in found {
            let key = std::fs::canonicalize(&file).unwrap_or_else(|_| file.clone());
            if seen.insert(key) {
                res.push(file);
            }
        }
    }
    Ok(res)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let path = entry.path();
        // The entry's own type: a link is not followed here.
        let kind = entry.file_type()?;
        let fsa = path.extension().is_some_and(|e| e == "fsa");
        if kind.is_dir() {
            walk(&path, out)?;
        } else if fsa && (kind.is_file() || (kind.is_symlink() && path.is_file())) {
            out.push(path);
        }
    }
    Ok(())
}
