//! `fsac export --to smach|bt|scxml|yasmin`: every target writes the shipped
//! automata; a construct a target cannot express is E0800 naming the state,
//! exit 1, and no file (the library runs are in `robot_py.rs`).

use crate::support::{code, fsac_bin, root, stderr};

#[test]
fn every_target_exports_the_examples() {
    let dir = tempfile::tempdir().expect("temp dir");
    for to in ["smach", "bt", "scxml", "yasmin"] {
        for spec in ["examples/explorer.fsa", "examples/pregrasp-evolved.fsa"] {
            let out = dir.path().join(format!("out.{to}"));
            let run = fsac_bin(
                &[
                    "export",
                    "--to",
                    to,
                    spec,
                    "-o",
                    out.to_str().expect("utf-8"),
                ],
                &root(),
            );
            assert_eq!(code(&run), 0, "{to} {spec}: {}", stderr(&run));
            let text = std::fs::read_to_string(&out).expect("written");
            assert!(text.contains("NeuralNetwork_49"), "{to} {spec}");
            if spec.contains("pregrasp") {
                assert!(text.contains("Explorer_13"), "{to}: the nested automaton");
            }
        }
    }
}

#[test]
fn an_unexpressible_construct_is_e0800_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = dir.path().join("seq.fsa");
    std::fs::write(
        &spec,
        "robot skill Sequence -> done | exit stop {\n    stop\n}\n\nfsa M -> stop {\n    start S\n    state S = Sequence {\n        done -> S\n    }\n}\n",
    )
    .expect("write");
    let out = dir.path().join("m.xml");
    let run = fsac_bin(
        &["export", "--to", "bt", "seq.fsa", "-o", "m.xml"],
        dir.path(),
    );
    assert_eq!(code(&run), 1, "{}", stderr(&run));
    let err = stderr(&run);
    assert!(
        err.contains("E0800") && err.contains("state `S`") && err.contains("Sequence"),
        "{err}"
    );
    assert!(!out.exists(), "no partial file");
    // The other targets can say it.
    let ok = fsac_bin(
        &["export", "--to", "scxml", "seq.fsa", "-o", "m.scxml"],
        dir.path(),
    );
    assert_eq!(code(&ok), 0, "{}", stderr(&ok));
    let class = fsac_bin(
        &["export", "--to", "smach", "seq.fsa", "-o", "m.py"],
        dir.path(),
    );
    assert_eq!(code(&class), 0, "{}", stderr(&class));
}
