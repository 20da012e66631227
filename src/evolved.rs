//! The evolved file: the automaton a search found, written as ordinary
//! `.fsa` source with its provenance header and the `use` lines it needs
//! where it is written, then checked again as a user would check it.
//!
//! Nothing here touches the file system: the caller says where the file
//! goes ([`Place`]: the output folder and how to find a source file) and
//! hands a `Loader` for the re-check, so tests reach all of it in memory.

use crate::check::{Checked, CheckedEvolve};
use crate::evolve::RunResult;
use crate::fsa::emit::{to_syntax, EmitOptions, UseLine};
use crate::fsa::{Fsa, SkillId};
use crate::settings::Settings;
use crate::source::Loader;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Where the evolved file goes, as far as its `use` lines care.
pub struct Place<'a> {
    /// The folder the file is written in, absolute.
    pub dir: PathBuf,
    /// The project folder the file would have without a `project` line (the
    /// nearest folder above `dir` holding `fsa.toml`, else `dir`), absolute.
    pub root: PathBuf,
    /// The spec's project folder, absolute: where the file's `project` line
    /// points when the modules are under neither `dir` nor `root`.
    pub spec_root: PathBuf,
    /// The absolute path of a source file by its name in the check (the
    /// caller resolves it, usually with the file system).
    pub locate: &'a dyn Fn(&str) -> Result<PathBuf, String>,
}

/// What a run found, and how it ran: everything the header and the item say.
pub struct Found<'a> {
    /// The search's best, skills by table row.
    pub fsa: &'a Fsa,
    pub run: &'a RunResult,
    pub settings: &'a Settings,
    /// The spec as named in the header: as the output's folder sees it (the CLI
    /// passes its path relative to that folder), so not the working directory.
    pub spec: &'a Path,
}

/// What to write: the source, and whether it checked.
#[derive(Debug)]
pub struct Evolved {
    pub text: String,
    /// The re-check of `text` from where it is written (errors here are fsac's bugs).
    pub recheck: Checked,
}

/// How the evolved file reaches the modules it uses.
#[derive(Clone, Debug, Default)]
pub struct Imports {
    /// The `project` line's folder, relative to the file's folder (`/`
    /// separators), when neither the folder beside nor the file's own project
    /// folder holds the modules.
    pub project: Option<String>,
    pub uses: Vec<UseLine>,
}

/// The `use` lines the file needs: module paths beside its folder when the
/// module is below it, else from its project folder (adding a `project` line
/// pointing at the spec's when the file's own does not hold the module).
/// `used` limits the imports to the skills the automaton has states of;
/// `None` imports all of the item's skills (to find out, before a run,
/// whether the output can be written there at all).
pub fn use_lines(
    checked: &Checked,
    item: &CheckedEvolve,
    place: &Place<'_>,
    used: Option<&[SkillId]>,
) -> Result<Imports, String> {
    let mut by_file: Vec<(String, Vec<String>)> = Vec::new();
    let mut add = |file: &str, name: &str| match by_file.iter_mut().find(|(f, _)| f == file) {
        Some((_, names)) => {
            if !names.iter().any(|n| n == name) {
                names.push(name.to_string())
            }
        }
        None => by_file.push((file.to_string(), vec![name.to_string()])),
    };
    for skill in &item.skills {
        if used.is_some_and(|u| !u.contains(skill)) {
            continue;
        }
        let row = &checked.table.skills[skill.0 as usize];
        add(&row.file, &row.name);
    }
    if let (Some(r), Some(program)) = (item.reward, &checked.program) {
        // From the file that declares the reward (a `use` does not pass on
        // what its file imported).
        let reward = &program.rewards[r];
        let file = checked
            .sources
            .iter()
            .find(|(id, _)| *id == reward.span.source)
            .or_else(|| checked.sources.iter().next())
            .map(|(_, s)| s.name.clone())
            .unwrap_or_default();
        add(&file, &reward.name);
    }
    // The properties it satisfies, from the files that declare them.
    for p in &item.properties {
        let file = checked
            .sources
            .iter()
            .find(|(id, _)| *id == p.span.source)
            .or_else(|| checked.sources.iter().next())
            .map(|(_, s)| s.name.clone())
            .unwrap_or_default();
        add(&file, &p.name);
    }
    let mut located = Vec::with_capacity(by_file.len());
    for (file, names) in by_file {
        let full = match file.strip_prefix("std/") {
            Some(_) => None,
            None => Some((place.locate)(&file)?),
        };
        located.push((file, full, names));
    }
    // A module below neither the file's folder nor its project folder is
    // reached through a `project` line naming the spec's project folder.
    let away = |full: &PathBuf| !full.starts_with(&place.dir) && !full.starts_with(&place.root);
    let project = located
        .iter()
        .any(|(_, full, _)| full.as_ref().is_some_and(away))
        .then(|| relative(&place.dir, &place.spec_root));
    let root = if project.is_some() {
        &place.spec_root
    } else {
        &place.root
    };
    let uses = located
        .into_iter()
        .map(|(file, full, names)| {
            let module = match full {
                None => std_path(&file),
                Some(full) => {
                    let rel = full
                        .strip_prefix(&place.dir)
                        .or_else(|_| full.strip_prefix(root))
                        .map_err(|_| {
                            format!(
                                "`{file}` is outside the spec's project folder `{}`",
                                place.spec_root.display()
                            )
                        })?;
                    module_path(&file, rel)?
                }
            };
            Ok(UseLine { module, names })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(Imports { project, uses })
}

/// `std/geometry.fsa` is `std.geometry`.
fn std_path(file: &str) -> Vec<String> {
    let rest = file.strip_prefix("std/").unwrap_or(file);
    std::iter::once("std".to_string())
        .chain(rest.trim_end_matches(".fsa").split('/').map(String::from))
        .collect()
}

/// The path from folder `from` to `to` (both absolute), `/`-separated:
/// `..` up to their common folder, then down.
pub fn relative(from: &Path, to: &Path) -> String {
    let a: Vec<_> = from.components().collect();
    let b: Vec<_> = to.components().collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let parts: Vec<String> = std::iter::repeat_n("..".to_string(), a.len() - common)
        .chain(
            b[common..]
                .iter()
                .map(|c| c.as_os_str().to_string_lossy().into_owned()),
        )
        .collect();
    if parts.is_empty() {
        ".".to_string()
    } else {
        parts.join("/")
    }
}

/// `pr2/skills.fsa` (below the folder a `use` resolves from) is `pr2.skills`.
fn module_path(file: &str, rel: &Path) -> Result<Vec<String>, String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.last_mut() {
        *last = last.trim_end_matches(".fsa").to_string();
    }
    if let Some(bad) = parts.iter().find(|p| !crate::syntax::is_module_name(p)) {
        return Err(format!("`{bad}` (in the path of `{file}`) is not a name a `use` can spell (letters, digits, `_`, and `-` between them, not first a digit); rename it"));
    }
    Ok(parts)
}

/// The evolved file of what a run found: provenance header, `use` lines
/// for the skills it has states of, the automaton with the run's limit and
/// reward; then checked again, as `name` in `place`, through `loader`.
pub fn assemble(
    checked: &Checked,
    item: &CheckedEvolve,
    found: &Found<'_>,
    place: &Place<'_>,
    name: &str,
    loader: &dyn Loader,
) -> Result<Evolved, String> {
    let used: Vec<SkillId> = found.fsa.states.iter().map(|s| s.skill).collect();
    let imports = use_lines(checked, item, place, Some(&used))?;
    let records = source_records(checked, &place.dir, place.locate);
    let text = source(checked, item, found, imports, &records);
    let recheck = crate::check::check(name, &text, loader);
    Ok(Evolved { text, recheck })
}

/// The source of the evolved automaton, with its provenance in a header comment.
fn source(
    checked: &Checked,
    item: &CheckedEvolve,
    found: &Found<'_>,
    imports: Imports,
    records: &[(String, String)],
) -> String {
    let Found {
        fsa,
        run,
        settings,
        spec,
    } = *found;
    let reward = item
        .reward
        .and_then(|r| checked.program.as_ref().map(|p| p.rewards[r].name.clone()));
    let options = EmitOptions {
        project: imports.project,
        uses: imports.uses,
        limit: Some(settings.max_transitions),
        reward,
        success: item.success.clone(),
        satisfies: item.properties.iter().map(|p| p.name.clone()).collect(),
    };
    let file = to_syntax(fsa, &checked.table.signatures(), &options);
    let hash = sources_hash(checked);
    let spec_name = spec.to_string_lossy().replace('\\', "/");
    let mut header = format!(
        "// Evolved by fsac from {spec_name} (sources sha256 {hash}), seed {}, generation {} of {}{}.\n",
        settings.seed,
        run.generation,
        settings.generations,
        if run.stopped { ", stopped early" } else { "" }
    );
    if settings.runs > 1 {
        header.push_str(&format!(
            "// The answer of run {} of a portfolio of {} (that run alone: seed {}).\n",
            run.run,
            settings.runs,
            crate::evolve::search::run_seed(settings.seed, run.run)
        ));
    }
    // A cost's fitness is minus the cost: the header gives the cost.
    let cost = item
        .reward
        .and_then(|r| checked.program.as_ref()?.rewards.get(r))
        .is_some_and(|r| r.role == crate::check::ir::RewardRole::Cost);
    let sign = if cost { -1.0 } else { 1.0 };
    header.push_str(&format!(
        "// {} {} over {} trials",
        if cost { "Cost" } else { "Fitness" },
        short(sign * run.fitness),
        settings.trials
    ));
    match run.validation {
        Some(v) => header.push_str(&format!(
            "; {} on a re-test of {} trials (best of {} candidates).\n",
            short(sign * v),
            settings.final_trials,
            run.candidates
        )),
        None => header.push_str(".\n"),
    }
    let (monitored, proved): (Vec<_>, Vec<_>) = item
        .properties
        .iter()
        .partition(|p| p.property.is_monitored());
    if !proved.is_empty() {
        let names: Vec<&str> = proved.iter().map(|p| p.name.as_str()).collect();
        header.push_str(&format!(
            "// Satisfies {} on every trace (proved; `fsac check` proves it again).\n",
            names.join(", ")
        ));
    }
    if !monitored.is_empty() {
        let names: Vec<&str> = monitored.iter().map(|p| p.name.as_str()).collect();
        header.push_str(&format!(
            "// Monitors {} (a world atom: not enforced by the search; `fsac eval` reports the violation rate).\n",
            names.join(", ")
        ));
    }
    header.push_str("// Re-test on fresh worlds with `fsac eval`.\n");
    header.push_str(&crate::fsa::format::lines(records));
    format!("{header}{}", crate::syntax::print(&file))
}

/// The hash of all of a spec's sources together, as the header's first
/// line records it: each name relative to the spec's folder and each text,
/// in the check's order.
pub fn sources_hash(checked: &Checked) -> String {
    // Names relative to the spec's folder, both without `.` and `x/..`: the
    // hash is the same from any working directory, however the spec is named.
    let entry = checked.sources.iter().next().map(|(_, s)| s.name.as_str());
    let folder = crate::source::lexical_path(
        entry
            .and_then(|e| Path::new(e).parent())
            .unwrap_or(Path::new("")),
    );
    let mut hasher = Sha256::new();
    for (_, source) in checked.sources.iter() {
        let name = if source.name.starts_with("std/") || source.name.starts_with('<') {
            source.name.clone()
        } else {
            let path = crate::source::lexical_path(Path::new(&source.name));
            if path.is_absolute() == folder.is_absolute() {
                relative(&folder, &path)
            } else {
                path.to_string_lossy().into_owned()
            }
            .replace('\\', "/")
        };
        hasher.update(name.as_bytes());
        hasher.update([0]);
        hasher.update(source.text.as_bytes());
        hasher.update([0]);
    }
    let digest = hasher.finalize();
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// Each source of a check, as the header's `source` lines record it: its
/// name relative to `dir` (the evolved file's folder, absolute; `std/...`
/// as it is) and the hash of its text. `locate` gives a source's absolute
/// path by its name in the check (a name it cannot place is kept as it is).
pub fn source_records(
    checked: &Checked,
    dir: &Path,
    locate: &dyn Fn(&str) -> Result<PathBuf, String>,
) -> Vec<(String, String)> {
    checked
        .sources
        .iter()
        .map(|(_, source)| {
            let name = if source.name.starts_with("std/") || source.name.starts_with('<') {
                source.name.clone()
            } else {
                match locate(&source.name) {
                    Ok(full) => relative(dir, &full),
                    Err(_) => source.name.replace('\\', "/"),
                }
            };
            (name, crate::fsa::format::text_hash(&source.text))
        })
        .collect()
}

/// A source the evolved file was evolved from whose text is not the one
/// it now reads.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stale {
    /// The source, as the header names it; `None` for a file that records
    /// only the hash of all its sources together (written before per-file
    /// hashes), which cannot say which file changed.
    pub file: Option<String>,
    pub recorded: String,
    pub now: String,
}

/// The sources an evolved file records (`header`) whose text differs from
/// what it reads now (`now`: [`source_records`] of its own check, from its
/// own folder). A recorded source it no longer reads is not compared.
pub fn stale_sources(header: &crate::fsa::format::Header, now: &[(String, String)]) -> Vec<Stale> {
    header
        .sources
        .iter()
        .filter_map(|(name, recorded)| {
            let (_, hash) = now.iter().find(|(n, _)| n == name)?;
            (hash != recorded).then(|| Stale {
                file: Some(name.clone()),
                recorded: recorded.clone(),
                now: hash.clone(),
            })
        })
        .collect()
}

fn short(v: f64) -> String {
    format!("{:.4}", v)
}
