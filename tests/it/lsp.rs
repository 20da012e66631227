//! `fsac lsp` spoken to through its stdin and stdout, as an editor does:
//! the lifecycle, diagnostics across open files (unsaved buffers first),
//! hover, definition (into `std` too), symbols, completion, formatting,
//! error responses, and 1,000 random edits and requests it must survive.

use crate::support::{examples_copy, root};
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

struct Client {
    child: Child,
    stdin: ChildStdin,
    rx: Receiver<Value>,
    next_id: i64,
    /// Notifications received while waiting for responses.
    notes: Vec<Value>,
}

const WAIT: Duration = Duration::from_secs(30);

impl Client {
    fn start(dir: &Path) -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
            .arg("lsp")
            .current_dir(dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("fsac lsp starts");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            loop {
                let mut len = None;
                loop {
                    let mut line = String::new();
                    if r.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(n) = line.strip_prefix("Content-Length: ") {
                        len = n.parse::<usize>().ok();
                    }
                }
                let mut body = vec![0; len.expect("a Content-Length header")];
                if r.read_exact(&mut body).is_err() {
                    return;
                }
                let v: Value = serde_json::from_slice(&body).expect("JSON from the server");
                if tx.send(v).is_err() {
                    return;
                }
            }
        });
        let mut c = Client {
            child,
            stdin,
            rx,
            next_id: 0,
            notes: Vec::new(),
        };
        let init = c.request(
            "initialize",
            json!({"processId": null, "rootUri": null, "capabilities": {}}),
        );
        assert!(
            init["result"]["capabilities"]["hoverProvider"] == true,
            "{init}"
        );
        c.notify("initialized", json!({}));
        c
    }

    fn send(&mut self, v: &Value) {
        let body = v.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("write");
        self.stdin.flush().expect("flush");
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    /// Sends a request and waits for its response (the whole message).
    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(&json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        loop {
            let v = self.rx.recv_timeout(WAIT).expect("a response in time");
            if v["id"] == id {
                return v;
            }
            self.notes.push(v);
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        if let Some(k) = self.notes.iter().position(|n| {
            n["method"] == "textDocument/publishDiagnostics" && n["params"]["uri"] == uri
        }) {
            let n = self.notes.remove(k);
            return n["params"]["diagnostics"]
                .as_array()
                .cloned()
                .unwrap_or_default();
        }
        loop {
            match self.rx.recv_timeout(WAIT) {
                Ok(n)
                    if n["method"] == "textDocument/publishDiagnostics"
                        && n["params"]["uri"] == uri =>
                {
                    return n["params"]["diagnostics"]
                        .as_array()
                        .cloned()
                        .unwrap_or_default();
                }
                Ok(n) => self.notes.push(n),
                Err(RecvTimeoutError::Timeout) => panic!("no diagnostics for {uri}"),
                Err(RecvTimeoutError::Disconnected) => panic!("the server died"),
            }
        }
    }

    fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": uri, "languageId": "fsa", "version": 1, "text": text}}),
        );
    }

    fn change_all(&mut self, uri: &str, version: i64, text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [{"text": text}]}),
        );
    }

    /// shutdown, exit, and the exit status.
    fn finish(mut self) -> i32 {
        let r = self.request("shutdown", Value::Null);
        assert!(r.get("error").is_none(), "{r}");
        self.notify("exit", Value::Null);
        let status = self.child.wait().expect("the server exits");
        status.code().unwrap_or(-1)
    }
}

fn uri(path: &Path) -> String {
    format!("file://{}", path.display())
}

fn at(line: u32, character: u32, uri: &str) -> Value {
    json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}})
}

/// Line and column of the first `needle` in `text` (UTF-8 = UTF-16 here: ASCII).
fn find(text: &str, needle: &str) -> (u32, u32) {
    let i = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} in the text"));
    let line = text[..i].matches('\n').count() as u32;
    let col = (i - text[..i].rfind('\n').map_or(0, |j| j + 1)) as u32;
    (line, col)
}

#[test]
fn lifecycle_and_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut c = Client::start(dir.path());
    let r = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(r["error"]["code"], -32601, "{r}");
    let r = c.request("textDocument/hover", at(0, 0, "file:///not/open.fsa"));
    assert!(r["error"]["code"].is_i64(), "{r}");
    let r = c.request("textDocument/hover", json!({"bad": true}));
    assert_eq!(r["error"]["code"], -32602, "{r}");
    // A frame whose body is not JSON-RPC is skipped; the server goes on.
    let junk = "{not json";
    write!(c.stdin, "Content-Length: {}\r\n\r\n{junk}", junk.len()).expect("write");
    let r = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(r["error"]["code"], -32601, "{r}");
    assert_eq!(c.finish(), 0);

    // exit without shutdown: status 1.
    let mut c = Client::start(dir.path());
    c.notify("exit", Value::Null);
    let status = c.child.wait().expect("exits");
    assert_eq!(status.code(), Some(1));
}

#[test]
fn diagnostics_follow_unsaved_imports() {
    let dir = tempfile::tempdir().expect("temp dir");
    let a = dir.path().join("a.fsa");
    let b = dir.path().join("b.fsa");
    let a_text = "use b.X\nconst Y: real = X + 1\n";
    let b_text = "const X: real = 2\n";
    std::fs::write(&a, a_text).expect("write");
    std::fs::write(&b, b_text).expect("write");
    let (ua, ub) = (uri(&a), uri(&b));
    let mut c = Client::start(dir.path());
    c.open(&ua, a_text);
    assert_eq!(c.diagnostics(&ua), Vec::<Value>::new());
    c.open(&ub, b_text);
    assert!(c.diagnostics(&ub).is_empty());
    // a imports b: it is rechecked with b's buffer.
    assert!(c.diagnostics(&ua).is_empty());
    // b's buffer loses X (not saved): a, which imports it, is rechecked against the buffer.
    c.change_all(&ub, 2, "const Z: real = 2\n");
    assert!(c.diagnostics(&ub).is_empty());
    let da = c.diagnostics(&ua);
    assert_eq!(da[0]["code"], "E0106", "{da:?}");
    assert_eq!(da[0]["range"]["start"]["line"], 0);
    // An error of a's own, then its fix.
    c.change_all(&ua, 2, "use b.Z\nconst Y: real = Z + nope\n");
    let da = c.diagnostics(&ua);
    assert_eq!(da.len(), 1, "{da:?}");
    assert_eq!(da[0]["code"], "E0101");
    assert_eq!(da[0]["range"]["start"], json!({"line": 1, "character": 20}));
    assert!(da[0]["codeDescription"]["href"]
        .as_str()
        .is_some_and(|h| h.ends_with("E0101.md")));
    // Hover on the error explains its code.
    let h = c.request("textDocument/hover", at(1, 21, &ua));
    assert!(
        h["result"]["contents"]["value"]
            .as_str()
            .is_some_and(|v| v.contains("E0101")),
        "{h}"
    );
    c.change_all(&ua, 3, "use b.Z\nconst Y: real = Z\n");
    assert!(c.diagnostics(&ua).is_empty());
    // Closing b: a now reads b from disk, which has no Z.
    c.notify(
        "textDocument/didClose",
        json!({"textDocument": {"uri": ub}}),
    );
    assert!(c.diagnostics(&ub).is_empty());
    let da = c.diagnostics(&ua);
    assert_eq!(
        da.first().map(|d| d["code"].clone()),
        Some(json!("E0106")),
        "{da:?}"
    );
    // A syntax error is a diagnostic, not a dead server.
    c.change_all(&ua, 4, "use b.\nconst {{{");
    let da = c.diagnostics(&ua);
    assert!(da.iter().any(|d| d["code"] == "E0001"), "{da:?}");
    assert_eq!(c.finish(), 0);
}

#[test]
fn hover_definition_symbols_completion_formatting() {
    let dir = examples_copy();
    let explorer = dir.path().join("explorer.fsa");
    let spec = dir.path().join("explore.fsa");
    let skills = dir.path().join("pr2/skills.fsa");
    let text = std::fs::read_to_string(&explorer).expect("read");
    let spec_text = std::fs::read_to_string(&spec).expect("read");
    let skills_text = std::fs::read_to_string(&skills).expect("read");
    let (ue, us, uk) = (uri(&explorer), uri(&spec), uri(&skills));
    let mut c = Client::start(dir.path());
    c.open(&ue, &text);
    assert!(c.diagnostics(&ue).is_empty());

    // Hover on a state's skill: the signature.
    let (l, col) = find(&text, "= RobotMove");
    let h = c.request("textDocument/hover", at(l, col + 3, &ue));
    let v = h["result"]["contents"]["value"]
        .as_str()
        .unwrap_or("")
        .to_string();
    assert!(v.contains("skill RobotMove -> success | failure"), "{h}");
    assert!(v.contains("reads `net: real[3]`"), "{v}");
    // On a state name: its skill.
    let (l, col) = find(&text, "state NeuralNetwork_18");
    let h = c.request("textDocument/hover", at(l, col + 8, &ue));
    let v = h["result"]["contents"]["value"].as_str().unwrap_or("");
    assert!(
        v.contains("state `NeuralNetwork_18` = `NeuralNetwork`"),
        "{h}"
    );
    assert!(v.contains("brain: ctrnn"), "{v}");

    // Definition: a transition's target state, then a skill in another file.
    let (l, col) = find(&text, "success -> RobotMove_23");
    let d = c.request("textDocument/definition", at(l, col + 12, &ue));
    let (dl, _) = find(&text, "state RobotMove_23");
    assert_eq!(d["result"]["uri"], ue.as_str(), "{d}");
    assert_eq!(d["result"]["range"]["start"]["line"], dl);
    let (l, col) = find(&text, "= RobotMove");
    let d = c.request("textDocument/definition", at(l, col + 3, &ue));
    assert_eq!(d["result"]["uri"], uk.as_str(), "{d}");
    assert_eq!(
        d["result"]["range"]["start"]["line"],
        find(&skills_text, "skill RobotMove").0
    );

    // Into std, served as a read-only file.
    c.open(&uk, &skills_text);
    assert!(c.diagnostics(&uk).is_empty());
    let (l, col) = find(&skills_text, "contains(");
    let (l, col) = if l < 8 {
        // The `use` line names it too; take a use in a body.
        let body = &skills_text[skills_text.find("{\n").unwrap_or(0)..];
        let k = skills_text.len() - body.len();
        let (bl, bc) = find(body, "contains(");
        let _ = k;
        let first_body_line = skills_text[..skills_text.find("{\n").unwrap_or(0)]
            .matches('\n')
            .count() as u32;
        (bl + first_body_line, if bl == 0 { bc + col } else { bc })
    } else {
        (l, col)
    };
    let d = c.request("textDocument/definition", at(l, col + 1, &uk));
    let target = d["result"]["uri"].as_str().unwrap_or("").to_string();
    assert!(
        target.contains("fsac-std-") && target.ends_with("/geometry.fsa"),
        "{d}"
    );
    let path = target.trim_start_matches("file://");
    let meta = std::fs::metadata(path).expect("the std copy exists");
    assert!(meta.permissions().readonly());

    // Symbols: the automaton with its states.
    let s = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": ue}}),
    );
    let syms = s["result"].as_array().expect("symbols");
    let fsa = syms
        .iter()
        .find(|x| x["name"] == "Explorer")
        .expect("the fsa");
    let states = text.matches("\n    state ").count();
    assert_eq!(
        fsa["children"].as_array().map(Vec::len),
        Some(states),
        "{fsa}"
    );

    // Completion: skills after `state X = `, outcomes in a state, settings in evolve.
    let edited = text.replacen(
        "    state NeuralNetwork_18 =",
        "    state New_1 = \n    state NeuralNetwork_18 =",
        1,
    );
    c.change_all(&ue, 2, &edited);
    let _ = c.diagnostics(&ue);
    let (l, col) = find(&edited, "state New_1 = ");
    let r = c.request("textDocument/completion", at(l, col + 14, &ue));
    let labels: Vec<&str> = r["result"]
        .as_array()
        .expect("items")
        .iter()
        .filter_map(|i| i["label"].as_str())
        .collect();
    assert!(
        labels.contains(&"RobotMove") && labels.contains(&"NeuralNetwork"),
        "{labels:?}"
    );
    c.change_all(&ue, 3, &text);
    let _ = c.diagnostics(&ue);
    let (l, _) = find(&text, "        failure -> NeuralNetwork_51");
    let r = c.request("textDocument/completion", at(l, 9, &ue));
    let labels: Vec<&str> = r["result"]
        .as_array()
        .expect("items")
        .iter()
        .filter_map(|i| i["label"].as_str())
        .collect();
    assert_eq!(labels, ["success", "failure"], "{r}");
    c.open(&us, &spec_text);
    let _ = c.diagnostics(&us);
    let (l, col) = find(&spec_text, "    population: 200");
    let r = c.request("textDocument/completion", at(l, col + 6, &us));
    let labels: Vec<&str> = r["result"]
        .as_array()
        .expect("items")
        .iter()
        .filter_map(|i| i["label"].as_str())
        .collect();
    assert!(
        labels.contains(&"population") && labels.contains(&"generations"),
        "{labels:?}"
    );
    let h = c.request("textDocument/hover", at(l, col + 6, &us));
    assert!(
        h["result"]["contents"]["value"]
            .as_str()
            .is_some_and(|v| v.contains("default `200`")),
        "{h}"
    );

    // Formatting gives what `fsac fmt` writes; a formatted file gives no edit.
    let messy = text.replacen(
        "    start NeuralNetwork_49",
        "  start    NeuralNetwork_49",
        1,
    );
    c.change_all(&ue, 4, &messy);
    let _ = c.diagnostics(&ue);
    let f = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": ue}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    assert_eq!(f["result"][0]["newText"], text.as_str(), "{f}");
    c.change_all(&ue, 5, &text);
    let _ = c.diagnostics(&ue);
    let f = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": ue}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    assert_eq!(f["result"], json!([]), "{f}");
    c.change_all(&ue, 6, "fsa {");
    let _ = c.diagnostics(&ue);
    let f = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": ue}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    assert_eq!(f["error"]["code"], -32803, "{f}");
    assert_eq!(c.finish(), 0);
}

/// 1,000 random edits (incremental, at random places, some past the end,
/// some splitting characters of several bytes) and requests at random
/// positions: the server answers every request and exits cleanly.
#[test]
fn survives_random_edits_and_requests() {
    let dir = examples_copy();
    let path = dir.path().join("explorer.fsa");
    let u = uri(&path);
    let mut text = std::fs::read_to_string(&path).expect("read");
    let mut c = Client::start(dir.path());
    c.open(&u, &text);
    let mut rng = rand::rngs::StdRng::seed_from_u64(10);
    let pieces = [
        "",
        "state ",
        "{",
        "}",
        "->",
        " exit ",
        "é",
        "😀",
        "\n",
        "\r\n",
        "[",
        "0.5",
        "use std.",
        "RobotMove",
        "=",
        "(",
        ")",
        "//",
    ];
    let methods = [
        "textDocument/hover",
        "textDocument/definition",
        "textDocument/completion",
        "textDocument/documentSymbol",
        "textDocument/formatting",
    ];
    let lines = |t: &str| t.matches('\n').count() as u32 + 1;
    for k in 0..1000 {
        let n = lines(&text);
        if rng.random_bool(0.6) {
            let (l1, c1) = (rng.random_range(0..n + 2), rng.random_range(0..90));
            let (l2, c2) = (l1 + rng.random_range(0..3), rng.random_range(0..90));
            let insert = pieces[rng.random_range(0..pieces.len())];
            c.notify(
                "textDocument/didChange",
                json!({"textDocument": {"uri": u, "version": k + 2}, "contentChanges": [{
                    "range": {"start": {"line": l1, "character": c1}, "end": {"line": l2, "character": c2}},
                    "text": insert
                }]}),
            );
            // Keep the client's idea of the text in step through a full resync now and then.
            if k % 50 == 0 {
                text = std::fs::read_to_string(&path).expect("read");
                c.change_all(&u, k + 2, &text);
            }
        } else {
            let method = methods[rng.random_range(0..methods.len())];
            let params = json!({
                "textDocument": {"uri": u},
                "position": {"line": rng.random_range(0..n + 3), "character": rng.random_range(0..120)},
                "options": {"tabSize": 4, "insertSpaces": true}
            });
            let r = c.request(method, params);
            assert!(
                r.get("result").is_some() || r["error"]["code"] != -32603,
                "{method}: {r}"
            );
        }
    }
    let r = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": u}}),
    );
    assert!(r.get("result").is_some(), "{r}");
    assert_eq!(c.finish(), 0);
    let _ = root();
}
