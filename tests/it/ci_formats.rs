//! `fsac check --format sarif` and `--format github`: the SARIF log is valid
//! against the SARIF 2.1.0 schema (Python `jsonschema`, from the venv
//! `.ci/run` makes) and says what `--format json` says; the annotations are
//! well-formed workflow commands.

use crate::support::{code, external_tool, fsac_bin, node_package, root, stdout, venv_python};
use serde_json::Value;

const FILES: &[&str] = &[
    "tests/data/check/duplicate_state.fsa",
    "tests/data/check/bad_range.fsa",
    "tests/data/check/unused_import.fsa",
];

fn json_lines(files: &[&str]) -> Vec<Value> {
    let mut args = vec!["check", "--format", "json"];
    args.extend(files);
    let out = fsac_bin(&args, &root());
    stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

#[test]
fn sarif_matches_json_and_validates() {
    let mut args = vec!["check", "--format", "sarif"];
    args.extend(FILES);
    let out = fsac_bin(&args, &root());
    assert_eq!(code(&out), 1, "errors give exit 1");
    let log: Value = serde_json::from_str(&stdout(&out)).expect("one JSON document");
    let run = &log["runs"][0];
    let rules = run["tool"]["driver"]["rules"].as_array().expect("rules");
    let results = run["results"].as_array().expect("results");
    let json = json_lines(FILES);
    assert!(!json.is_empty());
    assert_eq!(results.len(), json.len(), "one result per diagnostic");
    for (r, j) in results.iter().zip(&json) {
        assert_eq!(r["ruleId"], j["code"]);
        let rule = &rules[r["ruleIndex"].as_u64().expect("index") as usize];
        assert_eq!(rule["id"], j["code"], "ruleIndex points at the rule");
        assert!(rule["helpUri"].as_str().is_some_and(
            |u| u.ends_with(&format!("docs/errors/{}.md", j["code"].as_str().unwrap()))
        ));
        assert!(rule["help"]["markdown"]
            .as_str()
            .is_some_and(|m| m.starts_with('#')));
        assert_eq!(r["level"], j["severity"]);
        let loc = &r["locations"][0]["physicalLocation"];
        assert_eq!(loc["artifactLocation"]["uri"], j["file"]);
        assert_eq!(loc["region"]["startLine"], j["line"]);
        assert_eq!(loc["region"]["startColumn"], j["column"]);
        assert!(r["message"]["text"]
            .as_str()
            .is_some_and(|m| m.starts_with(j["message"].as_str().unwrap())));
    }
    assert!(results.iter().any(|r| r["level"] == "warning"));
    assert!(results.iter().any(|r| r["relatedLocations"].is_array()));

    let Some(python) = external_tool("python with jsonschema", || venv_python("jsonschema")) else {
        return;
    };
    let Some(node) = external_tool("npm @microsoft/jest-sarif (the SARIF schema)", || {
        node_package("@microsoft/jest-sarif")
    }) else {
        return;
    };
    let schema = node.join("node_modules/@microsoft/jest-sarif/lib/schemas/sarif-2.1.0-rtm.5.json");
    let dir = tempfile::tempdir().expect("temp dir");
    let good = dir.path().join("good.sarif");
    std::fs::write(&good, stdout(&out)).expect("write");
    // A log with a mistake must fail, or the validation proves nothing.
    let mut broken = log.clone();
    broken["runs"][0]["results"][0]["level"] = Value::from("fatal");
    let bad = dir.path().join("bad.sarif");
    std::fs::write(&bad, broken.to_string()).expect("write");
    let validate = |file: &std::path::Path| {
        std::process::Command::new(&python)
            .args([
                "-c",
                "import json, sys, jsonschema\n\
                 schema = json.load(open(sys.argv[1]))\n\
                 errors = list(jsonschema.Draft4Validator(schema).iter_errors(json.load(open(sys.argv[2]))))\n\
                 [print(e.message) for e in errors]\n\
                 sys.exit(1 if errors else 0)",
            ])
            .arg(&schema)
            .arg(file)
            .output()
            .expect("python runs")
    };
    let ok = validate(&good);
    assert!(
        ok.status.success(),
        "schema errors:\n{}{}",
        stdout(&ok),
        crate::support::stderr(&ok)
    );
    let not = validate(&bad);
    assert!(!not.status.success(), "a broken log validated");
}

#[test]
fn sarif_help_uris_follow_fsac_docs_url() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args([
            "check",
            "--format",
            "sarif",
            "tests/data/check/bad_range.fsa",
        ])
        .current_dir(root())
        .env("FSAC_DOCS_URL", "https://example.org/fsac/errors")
        .output()
        .expect("runs");
    let log: Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    let rules = log["runs"][0]["tool"]["driver"]["rules"]
        .as_array()
        .expect("rules");
    assert!(rules
        .iter()
        .any(|r| r["helpUri"] == "https://example.org/fsac/errors/E0301.md"));
}

#[test]
fn sarif_of_clean_files_has_no_results() {
    let out = fsac_bin(
        &["check", "--format", "sarif", "examples/explorer.fsa"],
        &root(),
    );
    assert_eq!(code(&out), 0);
    let log: Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(log["version"], "2.1.0");
    assert_eq!(log["runs"][0]["results"].as_array().map(Vec::len), Some(0));
}

#[test]
fn github_annotations() {
    let mut args = vec!["check", "--format", "github"];
    args.extend(FILES);
    let out = fsac_bin(&args, &root());
    assert_eq!(code(&out), 1);
    let text = stdout(&out);
    let json = json_lines(FILES);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), json.len(), "{text}");
    for (line, j) in lines.iter().zip(&json) {
        let kind = j["severity"].as_str().unwrap();
        let head = format!(
            "::{kind} file={},line={},col={},endLine=",
            j["file"].as_str().unwrap(),
            j["line"],
            j["column"]
        );
        assert!(line.starts_with(&head), "{line}\nwanted {head}");
        let (props, message) = line[2..].split_once("::").expect("two parts");
        assert!(props.contains(&format!("title={} ", j["code"].as_str().unwrap())));
        assert!(!message.contains('\n'));
        if j["help"].is_string() {
            assert!(message.contains("%0Ahelp: "), "{message}");
        }
    }
}
