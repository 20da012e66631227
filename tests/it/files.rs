//! The binary and the file system (issue 13): outputs that would replace
//! inputs, writes to links, devices and pipes, stale temporaries, `fmt` over
//! symlinked trees, closed pipes, model and module paths that leave the
//! project, and provenance that does not depend on the working directory.

use crate::support::{code, examples_copy, root, stderr};
use std::io::{BufRead, Read};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    crate::support::fsac_command()
}

fn fsac(args: &[&str], dir: &Path) -> Output {
    bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the fsac binary runs")
}

/// Runs fsac, killing it after `secs` (a read that blocks must fail the test, not hang it).
fn fsac_within(args: &[&str], dir: &Path, secs: u64) -> Output {
    let mut child = bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("fsac {args:?} still running after {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn shipped_csv() -> Vec<u8> {
    std::fs::read(root().join("examples/data/reachability.csv")).expect("shipped")
}

fn mkfifo(path: &Path) {
    let st = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(st.success(), "mkfifo {}", path.display());
}

use crate::support::TINY_EVOLVE as TINY;

// 1. An output that names an input is refused before the search.

#[test]
fn evolve_refuses_an_output_that_is_one_of_its_inputs() {
    let dir = examples_copy();
    let spec = std::fs::read(dir.path().join("explore.fsa")).expect("spec");
    let skills = std::fs::read(dir.path().join("pr2/skills.fsa")).expect("module");
    for target in ["explore.fsa", "./pr2/../explore.fsa", "pr2/skills.fsa"] {
        let mut args = vec!["evolve", "explore.fsa", "-o", target];
        args.extend(TINY);
        let out = fsac(&args, dir.path());
        assert_eq!(code(&out), 2, "-o {target}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains("would replace"), "{err}");
        assert!(
            !err.contains("finished generation"),
            "refused after the search: {err}"
        );
    }
    assert_eq!(
        std::fs::read(dir.path().join("explore.fsa")).expect("spec"),
        spec
    );
    assert_eq!(
        std::fs::read(dir.path().join("pr2/skills.fsa")).expect("module"),
        skills
    );
}

// 2. write_atomic and the targets it meets.

#[test]
fn a_written_symlink_stays_a_link_and_its_target_is_replaced() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("real.csv"), "old\n").expect("write");
    std::os::unix::fs::symlink("real.csv", dir.path().join("link.csv")).expect("symlink");
    let out = fsac(&["data", "reachability", "-o", "link.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let link = std::fs::symlink_metadata(dir.path().join("link.csv")).expect("link");
    assert!(
        link.file_type().is_symlink(),
        "the link was replaced by a file"
    );
    assert_eq!(
        std::fs::read(dir.path().join("real.csv")).expect("target"),
        shipped_csv()
    );
}

#[test]
fn a_replaced_file_keeps_its_mode() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("out.csv");
    std::fs::write(&path, "old\n").expect("write");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).expect("chmod");
    let out = fsac(&["data", "reachability", "-o", "out.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let mode = std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
    assert_eq!(std::fs::read(&path).expect("read"), shipped_csv());
}

#[test]
fn a_fifo_is_written_through_not_replaced() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fifo = dir.path().join("pipe.csv");
    mkfifo(&fifo);
    let (tx, rx) = std::sync::mpsc::channel();
    let reader_path = fifo.clone();
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let res = std::fs::File::open(&reader_path).and_then(|mut f| f.read_to_end(&mut bytes));
        let _ = tx.send(res.map(|_| bytes));
    });
    let out = fsac_within(&["data", "reachability", "-o", "pipe.csv"], dir.path(), 30);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let kind = std::fs::symlink_metadata(&fifo).expect("meta").file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced by a {kind:?}");
    let got = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("the reader got the data")
        .expect("read");
    assert_eq!(got, shipped_csv());
}

/// Devices are reached through links in a temporary folder, so that a
/// regression (a rename over the target) replaces the link, never `/dev/*`.
fn device_link(dir: &Path, name: &str, device: &str) {
    std::os::unix::fs::symlink(device, dir.join(name)).expect("symlink");
}

#[test]
fn dev_null_stays_a_device_and_dash_is_stdout() {
    let dir = tempfile::tempdir().expect("temp dir");
    device_link(dir.path(), "null.csv", "/dev/null");
    let out = fsac(&["data", "reachability", "-o", "null.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let link = std::fs::symlink_metadata(dir.path().join("null.csv")).expect("link");
    assert!(
        link.file_type().is_symlink(),
        "the link to /dev/null was replaced"
    );
    let kind = std::fs::metadata("/dev/null").expect("meta").file_type();
    assert!(kind.is_char_device(), "/dev/null is now a {kind:?}");

    let out = fsac(&["data", "reachability", "-o", "-"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert_eq!(out.stdout, shipped_csv());
    assert!(
        !dir.path().join("-").exists(),
        "`-o -` wrote a file named `-`"
    );
}

#[test]
fn a_full_disk_is_an_error() {
    let dir = tempfile::tempdir().expect("temp dir");
    device_link(dir.path(), "full.csv", "/dev/full");
    let out = fsac(&["data", "reachability", "-o", "full.csv"], dir.path());
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("error: cannot write `full.csv`"), "{err}");
    assert!(err.contains("No space left"), "{err}");
    let link = std::fs::symlink_metadata(dir.path().join("full.csv")).expect("link");
    assert!(
        link.file_type().is_symlink(),
        "the link to /dev/full was replaced"
    );
}

// 6. Temporaries a killed writer left behind are removed by the next write.

#[test]
fn a_stale_temporary_is_removed_by_the_next_write() {
    let dir = tempfile::tempdir().expect("temp dir");
    // No process has this id (above Linux's pid_max).
    let stale = dir.path().join(".again.csv.fsac-tmp-999999999");
    std::fs::write(&stale, "half").expect("write");
    let other = dir.path().join(".other.csv.fsac-tmp-999999999");
    std::fs::write(&other, "half").expect("write");
    let out = fsac(&["data", "reachability", "-o", "again.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(!stale.exists(), "the stale temporary is still there");
    assert!(other.exists(), "a temporary of another target was removed");
    assert_eq!(
        std::fs::read(dir.path().join("again.csv")).expect("out"),
        shipped_csv()
    );
}

// 3. fmt over trees with symlinks.

const MESSY: &str = "fn   f(x:real)->real{x}\n";

#[test]
fn fmt_skips_linked_dirs_formats_linked_files_and_lists_each_file_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    let tree = dir.path().join("tree");
    let outside = dir.path().join("outside");
    std::fs::create_dir_all(&tree).expect("mkdir");
    std::fs::create_dir_all(&outside).expect("mkdir");
    std::fs::write(tree.join("a.fsa"), MESSY).expect("write");
    std::fs::write(outside.join("o.fsa"), MESSY).expect("write");
    std::fs::write(outside.join("t.fsa"), MESSY).expect("write");
    std::os::unix::fs::symlink("../outside", tree.join("out")).expect("dir link");
    std::os::unix::fs::symlink("../outside/t.fsa", tree.join("link.fsa")).expect("file link");
    std::os::unix::fs::symlink(".", tree.join("loop")).expect("loop");

    let out = fsac(&["fmt", "--check", "tree", "tree/a.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let listed = String::from_utf8_lossy(&out.stdout).into_owned();
    let mut lines: Vec<&str> = listed.lines().collect();
    lines.sort();
    assert_eq!(lines, ["tree/a.fsa", "tree/link.fsa"], "{listed}");

    let out = fsac(&["fmt", "tree"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert_ne!(
        std::fs::read_to_string(tree.join("a.fsa")).expect("a"),
        MESSY
    );
    assert_eq!(
        std::fs::read_to_string(outside.join("o.fsa")).expect("o"),
        MESSY,
        "fmt followed a linked directory"
    );
    let link = std::fs::symlink_metadata(tree.join("link.fsa")).expect("link");
    assert!(
        link.file_type().is_symlink(),
        "the link was replaced by a file"
    );
    assert_ne!(
        std::fs::read_to_string(outside.join("t.fsa")).expect("t"),
        MESSY
    );
}

// 4. A reader that closes the pipe early ends fsac quietly.

#[test]
fn a_closed_stdout_is_not_a_panic() {
    let ex = root().join("examples");
    let cases: [&[&str]; 6] = [
        &["run", "explorer.fsa", "--trace"],
        &["check", "--table", "explore.fsa"],
        &["explain", "E0101"],
        &["explain", "settings"],
        &["eval", "explorer.fsa", "--trials", "50"],
        &["dot", "figure2.fsa"],
    ];
    for args in cases {
        for read_a_line in [false, true] {
            let mut child = bin()
                .args(args)
                .current_dir(&ex)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn");
            let stdout = child.stdout.take().expect("stdout");
            if read_a_line {
                let mut line = String::new();
                let _ = std::io::BufReader::new(stdout).read_line(&mut line);
            } else {
                drop(stdout);
            }
            let out = child.wait_with_output().expect("wait");
            let err = stderr(&out);
            assert_eq!(code(&out), 0, "fsac {args:?}: {err}");
            assert!(!err.contains("panicked"), "fsac {args:?}: {err}");
        }
    }
}

// 5. Where a spec may read from.

fn model_spec(data: &str) -> String {
    format!(
        "model m = rbf_classifier(data: \"{data}\", inputs: 2, classes: 3, centers: 2, seed: 0)\n\n\
         world W {{\n    x: real = uniform(0, 1)\n    c: real = 0\n}}\n\n\
         skill C -> done {{\n    c = m.classify([x, x])\n    done\n}}\n"
    )
}

#[test]
fn model_data_outside_the_project_is_refused_without_quoting_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let proj = dir.path().join("proj");
    std::fs::create_dir_all(&proj).expect("mkdir");
    let up = "../".repeat(12);
    for data in [format!("{up}etc/passwd"), "/etc/passwd".to_string()] {
        std::fs::write(proj.join("spec.fsa"), model_spec(&data)).expect("write");
        let out = fsac(&["check", "spec.fsa"], &proj);
        assert_eq!(code(&out), 1, "{}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains("inside its project folder"), "{data}: {err}");
        assert!(
            !err.contains("root:"),
            "the file's content was quoted: {err}"
        );
    }
}

#[test]
fn special_and_huge_files_are_refused_without_reading_them() {
    let dir = tempfile::tempdir().expect("temp dir");
    // A FIFO as a module: refused at once, never opened (opening would block).
    mkfifo(&dir.path().join("m.fsa"));
    std::fs::write(dir.path().join("spec.fsa"), "use m.X\n").expect("write");
    let out = fsac_within(&["check", "spec.fsa"], dir.path(), 20);
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(
        stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );

    // A FIFO and a device as the entry file.
    let out = fsac_within(&["check", "m.fsa"], dir.path(), 20);
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(
        stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );
    // The memory limit keeps a reader of /dev/zero from taking the machine down.
    let sh = format!(
        "ulimit -v 2000000; exec {} check /dev/zero",
        env!("CARGO_BIN_EXE_fsac")
    );
    let out = Command::new("sh").args(["-c", &sh]).output().expect("sh");
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(
        stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );

    // Model data over the size limit (a sparse file: nothing is written).
    let big = std::fs::File::create(dir.path().join("big.csv")).expect("create");
    big.set_len(65 << 20).expect("set_len");
    std::fs::write(dir.path().join("spec.fsa"), model_spec("big.csv")).expect("write");
    let out = fsac_within(&["check", "spec.fsa"], dir.path(), 20);
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("64 MiB"), "{}", stderr(&out));
}

// 7. Provenance does not depend on the working directory.

#[test]
fn the_evolved_file_does_not_depend_on_the_working_directory() {
    let dir = examples_copy();
    let abs_spec = dir.path().join("explore.fsa");
    let abs_out = dir.path().join("c.fsa");
    let runs: [(PathBuf, &str, &str); 3] = [
        (dir.path().to_path_buf(), "explore.fsa", "a.fsa"),
        (dir.path().join("pr2"), "../explore.fsa", "../b.fsa"),
        (
            PathBuf::from("/"),
            abs_spec.to_str().expect("utf-8"),
            abs_out.to_str().expect("utf-8"),
        ),
    ];
    for (cwd, spec, output) in &runs {
        let mut args = vec!["evolve", *spec, "-o", *output];
        args.extend(TINY);
        let out = fsac(&args, cwd);
        assert_eq!(code(&out), 0, "{}", stderr(&out));
    }
    let a = std::fs::read_to_string(dir.path().join("a.fsa")).expect("a");
    let b = std::fs::read_to_string(dir.path().join("b.fsa")).expect("b");
    let c = std::fs::read_to_string(dir.path().join("c.fsa")).expect("c");
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert!(a.starts_with("// Evolved by fsac from explore.fsa "), "{a}");
}
