//! Versioned evolved files and stale sources (issue 26, cases 1 and 5):
//! files in the gene format (before values in units) are refused with the
//! upgrade named, `fsac upgrade` rewrites them into units in place, `fsac
//! diff` compares them in units, and the commands that score an evolved
//! file say which of its sources changed since it was evolved. Through the
//! binary, as a user meets them.

use crate::support::{code, copy_dir, examples_copy, fsac_command, root, stderr, stdout};
use fsac::fsa::param::real_text;
use std::path::Path;

fn fsac(args: &[&str], dir: &Path) -> std::process::Output {
    fsac_command()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("fsac runs")
}

/// A copy of `tests/data/formats/`.
fn formats_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("tests/data/formats"), dir.path());
    dir
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).expect("read")
}

/// The text after the header's comment lines.
fn body(text: &str) -> &str {
    let end = fsac::fsa::format::read(text).end;
    &text[end..]
}

/// Case 1: a gene-form file (`Move(step: [0.238], turn: [0.369])`, the old
/// emitter's layout) checked clean and scored its genes as metres. Now it is
/// E0421 at the list, with the upgrade in its help, and `eval` refuses it.
#[test]
fn a_gene_form_file_is_e0421_naming_the_upgrade() {
    let dir = formats_copy();
    let out = fsac(&["check", "genes.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("E0421"), "{err}");
    assert!(
        err.contains("genes.fsa:11:31"),
        "the span of `[0.238]`: {err}"
    );
    assert!(err.contains("`fsac upgrade genes.fsa`"), "{err}");
    let out = fsac(&["eval", "genes.fsa", "--trials", "10"], dir.path());
    assert_eq!(code(&out), 1, "eval must not score genes: {}", stdout(&out));

    // The network-only gene file of the examples (no scalar list to give it
    // away): its evolved header and all-[0, 1] weights in -3..3 do.
    let ex = examples_copy();
    std::fs::copy(
        root().join("tests/data/formats/explorer-format1.fsa"),
        ex.path().join("old.fsa"),
    )
    .expect("copy");
    let out = fsac(&["check", "old.fsa"], ex.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("E0421"), "{}", stderr(&out));
    // The committed explorer (units, every weight where it belongs) checks.
    let out = fsac(&["check", "explorer.fsa"], ex.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

/// `fsac upgrade` maps each gene g onto its parameter's range, lo + g × (hi −
/// lo) (what `Genome::to_fsa` did when values in units came in), in place,
/// keeping comments; records the sources when they are those the file was
/// evolved from; and an upgrade alone is no change to `fsac diff`.
#[test]
fn upgrade_rewrites_genes_into_units_in_place() {
    let dir = formats_copy();
    let before = dir.path().join("before.fsa");
    std::fs::copy(dir.path().join("genes.fsa"), &before).expect("copy");
    let out = fsac(&["upgrade", "genes.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(
        stdout(&out).contains("3 values from genes into units"),
        "{}",
        stdout(&out)
    );
    let text = read(&dir.path().join("genes.fsa"));
    let step = real_text(0.1 + 0.238 * (1.0 - 0.1));
    let turn = real_text(-3.0 + 0.369 * (3.0 - -3.0));
    assert!(
        text.contains(&format!("Move(step: {step}, turn: {turn})")),
        "{text}"
    );
    assert!(text.contains("Think(brain: [-1.0, 1.0, 2.0])"), "{text}");
    assert!(
        text.contains("    // the move evolution found first\n"),
        "{text}"
    );
    let header = fsac::fsa::format::read(&text);
    assert_eq!(header.format.map(|f| f.0), Some(2), "{text}");
    assert!(
        header.sources.iter().any(|(n, _)| n == "skills.fsa"),
        "the combined hash matched, so each source is recorded: {text}"
    );
    let out = fsac(&["check", "genes.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    // Again: nothing changes.
    let out = fsac(&["upgrade", "genes.fsa"], dir.path());
    assert!(
        stdout(&out).contains("already in format 2"),
        "{}",
        stdout(&out)
    );
    assert_eq!(read(&dir.path().join("genes.fsa")), text);
    // Old against new: the same automaton, in units on both sides.
    let out = fsac(&["diff", "before.fsa", "genes.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}{}", stdout(&out), stderr(&out));
    assert!(!stdout(&out).contains("moved"), "{}", stdout(&out));
}

/// The commit that re-emitted `examples/explorer.fsa` in units: `fsac diff`
/// reported `brain 21 of 21 values moved` for the same automaton. Now the
/// two are equal, and upgrading the old file gives the committed one; so
/// for the pre-grasp automaton (networks of another shape, beside the
/// explorer it runs as a skill). The old files are those of `8366692^`.
#[test]
fn the_old_examples_are_the_committed_ones_in_units() {
    let ex = examples_copy();
    for (old, new) in [
        ("explorer-format1.fsa", "explorer.fsa"),
        ("pregrasp-format1.fsa", "pregrasp-evolved.fsa"),
    ] {
        let path = ex.path().join(old);
        std::fs::copy(root().join("tests/data/formats").join(old), &path).expect("copy");
        let out = fsac(&["diff", old, new], ex.path());
        assert_eq!(code(&out), 0, "{old}: {}{}", stdout(&out), stderr(&out));
        assert!(!stdout(&out).contains("values moved"), "{}", stdout(&out));
        let out = fsac(&["upgrade", old], ex.path());
        assert_eq!(code(&out), 0, "{old}: {}", stderr(&out));
        // Since then the pre-grasp answer claims its spec's properties
        // (issue 27): a `satisfies` line and their names in its `use` line.
        let committed = body(&read(&ex.path().join(new)))
            .replace(
                "use pregrasp.{grasp, found_first, ends}",
                "use pregrasp.grasp",
            )
            .replace("    satisfies found_first, ends\n", "");
        assert_eq!(body(&read(&path)), committed, "{old}");
    }
}

/// In a file of the current format a list for a scalar `real` is a
/// mistake, not genes: E0421 with the number to write.
#[test]
fn a_list_for_a_scalar_real_is_e0421() {
    let dir = formats_copy();
    let text = "// fsac format 2\nuse skills.{Move, far}\nfsa A -> stuck {\n    start Move_1\n    reward far\n    state Move_1 = Move(step: [0.5], turn: 0.0) {\n        moved -> Move_1\n    }\n}\n";
    std::fs::write(dir.path().join("a.fsa"), text).expect("write");
    let out = fsac(&["check", "a.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    let err = stderr(&out);
    assert!(err.contains("E0421") && err.contains("a.fsa:6:31"), "{err}");
    assert!(err.contains("write the number: `step: 0.5`"), "{err}");
    // A format this fsac does not know.
    std::fs::write(
        dir.path().join("b.fsa"),
        text.replace("format 2", "format 9").replace("[0.5]", "0.5"),
    )
    .expect("write");
    let out = fsac(&["check", "b.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0423"), "{}", stderr(&out));
}

/// Case 5: `eval` scored an evolved file against changed sources without a
/// word. The committed examples are silent; a changed source is named by
/// `eval`, `run` and `diff --eval`, in text and JSON.
#[test]
fn a_changed_source_is_named() {
    let ex = examples_copy();
    for file in [
        "explorer.fsa",
        "pregrasp-evolved.fsa",
        "hop-evolved.fsa",
        "targets-evolved.fsa",
    ] {
        let out = fsac(&["eval", file, "--trials", "20"], ex.path());
        assert_eq!(code(&out), 0, "{file}: {}", stderr(&out));
        assert!(!stale(&stderr(&out)), "{file}: {}", stderr(&out));
    }
    let skills = ex.path().join("pr2/skills.fsa");
    std::fs::write(&skills, read(&skills) + "\n// edited\n").expect("write");
    let out = fsac(&["eval", "explorer.fsa", "--trials", "20"], ex.path());
    let err = stderr(&out);
    assert!(
        err.contains("evolved from another `pr2/skills.fsa`"),
        "{err}"
    );
    assert!(
        !err.contains("explore.fsa`"),
        "only the changed file is named: {err}"
    );
    let out = fsac(
        &["eval", "explorer.fsa", "--trials", "20", "--format", "json"],
        ex.path(),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
    assert_eq!(json["stale_sources"][0]["file"], "pr2/skills.fsa", "{json}");
    let out = fsac(&["run", "explorer.fsa", "--format", "json"], ex.path());
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
    assert_eq!(json["stale_sources"][0]["file"], "pr2/skills.fsa", "{json}");
    let out = fsac(
        &[
            "diff",
            "figure2.fsa",
            "explorer.fsa",
            "--eval",
            "20",
            "--format",
            "json",
        ],
        ex.path(),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
    assert_eq!(
        json["stale_sources"][0]["automaton"], "explorer.fsa",
        "{json}"
    );
    assert_eq!(json["stale_sources"][0]["file"], "pr2/skills.fsa", "{json}");
    assert_eq!(
        json["stale_sources"][0]["recorded"].as_str().map(str::len),
        Some(16)
    );
}

/// A file written before per-file hashes records only the hash of all its
/// sources: a change is still reported, saying which file is unknown.
#[test]
fn an_old_header_says_the_combined_hash_differs() {
    let ex = examples_copy();
    let path = ex.path().join("explorer.fsa");
    let text = read(&path);
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("// fsac format") && !l.starts_with("// source sha256"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&path, &old).expect("write");
    let out = fsac(&["eval", "explorer.fsa", "--trials", "20"], ex.path());
    assert!(!stale(&stderr(&out)), "{}", stderr(&out));
    let spec = ex.path().join("explore.fsa");
    std::fs::write(&spec, read(&spec) + "\n// edited\n").expect("write");
    let out = fsac(&["eval", "explorer.fsa", "--trials", "20"], ex.path());
    let err = stderr(&out);
    assert!(
        err.contains("the hash of all its sources differs")
            && err.contains("which one changed is unknown"),
        "{err}"
    );
}

/// `fsac evolve` records the format and each source; editing the spec after
/// is named.
#[test]
fn evolve_records_each_source() {
    let dir = formats_copy();
    let out = fsac(&["evolve", "skills.fsa", "-o", "walk.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = read(&dir.path().join("walk.fsa"));
    let header = fsac::fsa::format::read(&text);
    assert_eq!(header.format.map(|f| f.0), Some(2), "{text}");
    assert_eq!(header.sources.len(), 1, "{text}");
    assert_eq!(header.sources[0].0, "skills.fsa", "{text}");
    let out = fsac(&["eval", "walk.fsa", "--trials", "10"], dir.path());
    assert!(!stale(&stderr(&out)), "{}", stderr(&out));
    let spec = dir.path().join("skills.fsa");
    std::fs::write(
        &spec,
        read(&spec).replace("reward far = x", "reward far = x * 2.0"),
    )
    .expect("write");
    let out = fsac(&["eval", "walk.fsa", "--trials", "10"], dir.path());
    assert!(
        stderr(&out).contains("evolved from another `skills.fsa`"),
        "{}",
        stderr(&out)
    );
}

/// An evolved file without a format line whose few list values happen to
/// lie in [0, 1] is read in units (as it was written since values in
/// units): the gene form is told only from eight values or more.
#[test]
fn a_few_values_in_the_unit_interval_are_units() {
    let dir = formats_copy();
    let text = "// Evolved by fsac from skills.fsa (sources sha256 35c1b1621409c3fa), seed 1, generation 2 of 2.\nuse skills.{Think, Stop, far}\nfsa A -> finished {\n    start Think_1\n    reward far\n    state Think_1 = Think(brain: [0.25, 0.75, 1.0]) {\n        thought -> Stop_2\n    }\n    state Stop_2 = Stop {}\n}\n";
    std::fs::write(dir.path().join("a.fsa"), text).expect("write");
    let out = fsac(&["check", "a.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

/// `fsac serve` says it too, on stderr (stdout is the robot's protocol).
#[test]
fn serve_names_a_changed_source_on_stderr() {
    let ex = examples_copy();
    let skills = ex.path().join("pr2/skills.fsa");
    std::fs::write(&skills, read(&skills) + "\n// edited\n").expect("write");
    let out = fsac_command()
        .args(["serve", "explorer.fsa", "--trials", "1"])
        .current_dir(ex.path())
        .stdin(std::process::Stdio::null())
        .output()
        .expect("fsac runs");
    assert!(
        stderr(&out).contains("evolved from another `pr2/skills.fsa`"),
        "{}",
        stderr(&out)
    );
    assert!(!stdout(&out).contains("warning"), "{}", stdout(&out));
}

/// Whether a command's stderr warns of changed sources (other warnings,
/// such as a state no trial visits, are not about the file's sources).
fn stale(err: &str) -> bool {
    err.contains("was evolved from")
}
