//! Modules anywhere (issue 9 item 5): `use` resolves beside the importer,
//! then from the project folder; `project` lines; `-` in module names; and
//! `fsac evolve -o` into any folder writes a file that checks there.

use crate::support::{code, copy_dir, examples_copy, fsac_bin, root, stderr, stdout};
use std::path::Path;

use crate::support::TINY_EVOLVE as TINY;

fn evolve(spec: &Path, output: &Path, cwd: &Path) {
    let mut args = vec![
        "evolve",
        spec.to_str().expect("utf-8"),
        "-o",
        output.to_str().expect("utf-8"),
    ];
    args.extend(TINY);
    let out = fsac_bin(&args, cwd);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

fn checks(file: &Path, cwd: &Path) {
    checks_in(file, cwd, &[]);
}

fn checks_in(file: &Path, cwd: &Path, flags: &[&str]) {
    let mut args = vec!["check"];
    args.extend(flags);
    args.push(file.to_str().expect("utf-8"));
    let out = fsac_bin(&args, cwd);
    assert_eq!(code(&out), 0, "{}{}", stdout(&out), stderr(&out));
}

#[test]
fn evolve_writes_outside_the_project_with_a_project_line_that_checks() {
    let project = examples_copy();
    let away = tempfile::tempdir().expect("temp dir");
    // A folder that does not exist yet is created.
    let output = away.path().join("runs/explorer.fsa");
    evolve(&project.path().join("explore.fsa"), &output, away.path());
    let text = std::fs::read_to_string(&output).expect("written");
    assert!(text.contains("\nproject \"../../"), "{text}");
    assert!(text.contains("use pr2.skills."), "{text}");
    // The header names the spec as seen from the output's folder.
    assert!(text.starts_with("// Evolved by fsac from ../../"), "{text}");
    // Its `project` line leaves its folder (no repository, no `fsa.toml`
    // around it), so alone it is refused (issue 23 item 3: a spec does not
    // choose its own project); with the project on the command line, as
    // evolve's note says, it checks and runs from any working directory,
    // and can be reused beside it by another file.
    let out = fsac_bin(&["check", output.to_str().expect("utf-8")], Path::new("/"));
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("--project"), "{}", stderr(&out));
    let root = project.path().canonicalize().expect("canonical");
    let root = root.to_str().expect("utf-8");
    let flags = ["--project", root];
    checks_in(&output, Path::new("/"), &flags);
    checks_in(Path::new("explorer.fsa"), &away.path().join("runs"), &flags);
    let out = fsac_bin(
        &[
            "eval",
            "--project",
            root,
            output.to_str().expect("utf-8"),
            "--trials",
            "20",
        ],
        Path::new("/"),
    );
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    // fmt keeps the line.
    let out = fsac_bin(
        &["fmt", "--check", output.to_str().expect("utf-8")],
        Path::new("/"),
    );
    assert_eq!(code(&out), 0, "{}{}", stdout(&out), stderr(&out));
}

#[test]
fn evolve_writes_below_the_project_and_resolves_from_its_root() {
    let project = examples_copy();
    let output = project.path().join("runs/today/explorer.fsa");
    evolve(&project.path().join("explore.fsa"), &output, project.path());
    let text = std::fs::read_to_string(&output).expect("written");
    assert!(!text.contains("project \""), "{text}");
    assert!(text.contains("use pr2.skills."), "{text}");
    assert!(text.contains("use explore.found"), "{text}");
    checks(&output, project.path());
    checks(
        Path::new("explorer.fsa"),
        &project.path().join("runs/today"),
    );
}

#[test]
fn a_file_name_with_a_dash_is_importable_and_evolve_uses_it() {
    let project = examples_copy();
    let spec = project.path().join("my-task.fsa");
    std::fs::copy(project.path().join("explore.fsa"), &spec).expect("copy");
    let output = project.path().join("out/my-explorer.fsa");
    evolve(&spec, &output, project.path());
    let text = std::fs::read_to_string(&output).expect("written");
    assert!(text.contains("use my-task.found"), "{text}");
    checks(&output, project.path());
    // And a hand-written `use` with a dash reads the file beside.
    std::fs::write(
        project.path().join("out/user.fsa"),
        "use my-explorer.Explorer\n",
    )
    .expect("w");
    let out = fsac_bin(&["check", "out/user.fsa"], project.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

#[test]
fn a_use_not_beside_its_file_is_read_from_the_project_folder_once() {
    let project = examples_copy();
    std::fs::create_dir_all(project.path().join("tasks")).expect("dir");
    // `pr2.world` is not beside `tasks/t.fsa`: it comes from the project
    // folder; `pr2/skills.fsa` reads `world.fsa` beside itself: the same
    // module, so `Room` is one type.
    std::fs::write(
        project.path().join("tasks/t.fsa"),
        "use pr2.world.Room\nuse pr2.skills.{RobotMove, ExitSuccess}\nevolve E {\n    world: Room\n    skills: RobotMove, ExitSuccess\n    reward: r\n}\nreward r = 1.0\n",
    )
    .expect("write");
    let out = fsac_bin(&["check", "tasks/t.fsa"], project.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    // The same from inside `tasks/`: the project folder is found upwards.
    let out = fsac_bin(&["check", "t.fsa"], &project.path().join("tasks"));
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

#[test]
fn project_lines_that_cannot_be_used_are_diagnostics() {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("examples"), &dir.path().join("examples"));
    std::fs::create_dir_all(dir.path().join("runs")).expect("dir");
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).expect("w");
    // The top folder is a project (so `runs/` may name `examples/`, beside it).
    write("fsa.toml", "");
    write("runs/missing.fsa", "project \"../nowhere\"\n");
    let out = fsac_bin(&["check", "runs/missing.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("E0120"), "{}", stderr(&out));

    write(
        "runs/a.fsa",
        "project \"../examples\"\nuse b.B\nuse pr2.world.Room\n",
    );
    write("runs/b.fsa", "project \"..\"\nconst B: real = 1.0\n");
    let out = fsac_bin(&["check", "runs/a.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("E0121"), "{}", stderr(&out));

    // The same folder named again is fine.
    write(
        "runs/b.fsa",
        "project \"../examples\"\nconst B: real = 1.0\n",
    );
    let out = fsac_bin(&["check", "runs/a.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

/// A module beside the output with the name of one the spec uses would be
/// read in its place by the written file, which would then name other
/// skills than the search ran: `evolve` refuses before the search, and
/// writes nothing.
#[test]
fn evolve_refuses_an_output_folder_that_shadows_a_module() {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("examples"), &dir.path().join("examples"));
    std::fs::create_dir_all(dir.path().join("out")).expect("dir");
    // Another file of the name of the explorer `pregrasp.fsa` uses.
    std::fs::copy(
        dir.path().join("examples/figure2.fsa"),
        dir.path().join("out/explorer.fsa"),
    )
    .expect("copy");
    let args = [
        &["evolve", "examples/pregrasp.fsa", "-o", "out/pre.fsa"][..],
        &TINY[..],
    ]
    .concat();
    let out = fsac_bin(&args, dir.path());
    assert_ne!(code(&out), 0, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("shadows") && err.contains("explorer.fsa"),
        "{err}"
    );
    assert!(!dir.path().join("out/pre.fsa").exists());
    // The same output folder without that file is fine to write to: the
    // refusal is about the shadow, not the folder.
    std::fs::remove_file(dir.path().join("out/explorer.fsa")).expect("rm");
    let out = fsac_bin(&args, dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}
