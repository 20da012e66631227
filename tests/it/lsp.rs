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
        Client::start_with(dir, &[])
    }

    /// With extra environment variables (`TMPDIR`).
    fn start_with(dir: &Path, envs: &[(&str, &Path)]) -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
            .arg("lsp")
            .current_dir(dir)
            .envs(envs.iter().copied())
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

    /// Bytes as they are, no framing added.
    fn send_raw(&mut self, bytes: &[u8]) {
        self.stdin.write_all(bytes).expect("write");
        self.stdin.flush().expect("flush");
    }

    /// The publishes for `uri` received so far (with those a request waited through).
    fn count_publishes(&self, uri: &str) -> usize {
        self.notes
            .iter()
            .filter(|n| {
                n["method"] == "textDocument/publishDiagnostics" && n["params"]["uri"] == uri
            })
            .count()
    }

    /// A framed message as bytes (to send several in one write).
    fn frame(v: &Value) -> Vec<u8> {
        let body = v.to_string();
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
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

fn labels(r: &Value) -> Vec<String> {
    r["result"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|i| i["label"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// Issue 23, item 4: the `std` copy lives in a folder of the user's own and
/// no link planted there (or at the old shared path) makes the server write
/// through it.
#[test]
fn std_copy_never_writes_through_links() {
    use std::os::unix::fs::{symlink, MetadataExt, PermissionsExt};
    let tmp = tempfile::tempdir().expect("temp dir");
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, "precious\n").expect("write");
    let uid = std::fs::metadata(tmp.path()).expect("meta").uid();
    let version = env!("CARGO_PKG_VERSION");
    // The old shared folder, made first by "another user".
    let shared = tmp.path().join(format!("fsac-std-{version}"));
    std::fs::create_dir(&shared).expect("mkdir");
    symlink(&victim, shared.join("geometry.fsa")).expect("symlink");
    // This user's own folder, holding a link (a leftover, or planted before it was private).
    let own = tmp.path().join(format!("fsac-std-{version}-u{uid}"));
    std::fs::create_dir(&own).expect("mkdir");
    std::fs::set_permissions(&own, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    symlink(&victim, own.join("geometry.fsa")).expect("symlink");

    let dir = tempfile::tempdir().expect("temp dir");
    let spec = dir.path().join("a.fsa");
    let text = "use std.geometry.distance\nconst D: real = distance(0, 0, 1, 1)\n";
    std::fs::write(&spec, text).expect("write");
    let u = uri(&spec);
    let definition_of_dist = |envs: &[(&str, &Path)]| -> String {
        let mut c = Client::start_with(dir.path(), envs);
        c.open(&u, text);
        let _ = c.diagnostics(&u);
        let (l, col) = find(text, "distance(");
        let d = c.request("textDocument/definition", at(l, col + 1, &u));
        assert_eq!(c.finish(), 0);
        d["result"]["uri"].as_str().unwrap_or("").to_string()
    };
    let target = definition_of_dist(&[("TMPDIR", tmp.path())]);
    assert_eq!(
        std::fs::read_to_string(&victim).expect("read"),
        "precious\n"
    );
    assert!(!std::fs::metadata(&victim)
        .expect("meta")
        .permissions()
        .readonly());
    assert_eq!(target, format!("file://{}/geometry.fsa", own.display()));
    let copy = std::fs::symlink_metadata(own.join("geometry.fsa")).expect("the copy");
    assert!(copy.file_type().is_file() && copy.permissions().readonly());

    // A folder by that name that others may write in, or a link to one, is refused.
    for planted in ["open", "link"] {
        let tmp = tempfile::tempdir().expect("temp dir");
        let own = tmp.path().join(format!("fsac-std-{version}-u{uid}"));
        let theirs = tmp.path().join("theirs");
        std::fs::create_dir(&theirs).expect("mkdir");
        std::fs::set_permissions(&theirs, std::fs::Permissions::from_mode(0o777)).expect("chmod");
        symlink(&victim, theirs.join("geometry.fsa")).expect("symlink");
        if planted == "open" {
            std::fs::rename(&theirs, &own).expect("rename");
        } else {
            symlink(&theirs, &own).expect("symlink");
        }
        let target = definition_of_dist(&[("TMPDIR", tmp.path())]);
        assert_eq!(
            target, "",
            "{planted}: no definition into a folder others control"
        );
        assert_eq!(
            std::fs::read_to_string(&victim).expect("read"),
            "precious\n",
            "{planted}"
        );
    }
}

/// Issue 23, item 7: hostile frames against the real process. Lengths no
/// client can follow end the server cleanly at the end of input (no abort,
/// no panic); a body over the limit, an endless header line, a bad
/// Content-Length, a body that is not UTF-8 and a lone surrogate are each
/// read past or repaired, and the server answers the next request.
#[test]
fn hostile_frames() {
    let dir = tempfile::tempdir().expect("temp dir");
    for length in ["100000000000", "18446744073709551615"] {
        let mut c = Client::start(dir.path());
        c.send_raw(format!("Content-Length: {length}\r\n\r\n{{}}").as_bytes());
        drop(c.stdin);
        let status = c.child.wait().expect("exits");
        assert_eq!(
            status.code(),
            Some(1),
            "Content-Length {length}: {status:?}"
        );
    }
    let mut c = Client::start(dir.path());
    // A body over the limit (17 MiB of JSON), read past: the user is told.
    let big = fsac::lsp::frame::MAX_BODY_BYTES + 1;
    let mut bytes = format!("Content-Length: {big}\r\n\r\n").into_bytes();
    bytes.resize(bytes.len() + big as usize, b' ');
    c.send_raw(&bytes);
    let r = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(r["error"]["code"], -32601, "{r}");
    assert!(
        c.notes.iter().any(|n| n["method"] == "window/showMessage"
            && n["params"]["message"]
                .as_str()
                .is_some_and(|m| m.contains("over the limit"))),
        "{:?}",
        c.notes
    );
    // A header line of 2 MB without a line end, then one: read past, not kept.
    let mut line = vec![b'X'; 2 << 20];
    line.extend_from_slice(b"\r\n\r\n");
    c.send_raw(&line);
    let r = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(r["error"]["code"], -32601, "{r}");
    // A Content-Length that is no number: the reader finds the next frame.
    c.send_raw(b"Content-Length: 99999999999999999999999\r\n\r\n{}");
    let r = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(r["error"]["code"], -32601, "{r}");
    // A didOpen whose body is not UTF-8, and one with a lone surrogate:
    // repaired, so the documents open and get their diagnostics.
    let (a, b) = (dir.path().join("a.fsa"), dir.path().join("b.fsa"));
    let (ua, ub) = (uri(&a), uri(&b));
    let open = |u: &str, text: &str| {
        Client::frame(
            &json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params":
            {"textDocument": {"uri": u, "languageId": "fsa", "version": 1, "text": text}}}),
        )
    };
    let mut bad = open(&ua, "const X: real = nope // MARK\n");
    let k = bad
        .windows(4)
        .position(|w| w == b"MARK")
        .expect("the marker");
    bad[k] = 0xff;
    c.send_raw(&bad);
    let body = json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params":
        {"textDocument": {"uri": ub, "languageId": "fsa", "version": 1,
        "text": "const Y: real = nope // SURR\n"}}})
    .to_string()
    .replace("SURR", "\\ud800");
    c.send_raw(format!("Content-Length: {}\r\n\r\n{body}", body.len()).as_bytes());
    let r = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": ub}}),
    );
    assert_eq!(r["result"][0]["name"], "Y", "{r}");
    assert_eq!(c.diagnostics(&ua)[0]["code"], "E0101");
    assert_eq!(c.diagnostics(&ub)[0]["code"], "E0101");
    assert_eq!(c.finish(), 0);
}

/// Issue 23, item 8: a buffer over the CLI's 8 MiB is not checked (one
/// diagnostic says why), and requests on it are refused.
#[test]
fn refuses_buffers_over_the_limit() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("big.fsa");
    let u = uri(&path);
    let line = "const X: real = nope // padding padding padding padding padding\n";
    let text = line.repeat((8 << 20) / line.len() + 1);
    let mut c = Client::start(dir.path());
    c.open(&u, &text);
    let d = c.diagnostics(&u);
    assert_eq!(d.len(), 1, "{:?}", &d[..d.len().min(3)]);
    let m = d[0]["message"].as_str().unwrap_or("");
    assert!(m.contains("over the limit of 8 MiB"), "{m}");
    let r = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": u}}),
    );
    assert_eq!(r["error"]["code"], -32803, "{r}");
    // Back under the limit, it is checked again.
    c.change_all(&u, 2, line);
    let d = c.diagnostics(&u);
    assert_eq!(d[0]["code"], "E0101", "{d:?}");
    assert_eq!(c.finish(), 0);
}

/// Issue 23, item 8: 30 keystrokes queued on a 14,000-line file are
/// checked at the latest version only, not once each.
#[test]
fn checks_the_latest_version_only() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("long.fsa");
    let u = uri(&path);
    // 30 stray characters: only the version after the 30th deletion checks clean.
    let text: String = std::iter::once("y".repeat(30))
        .chain((0..14_000).map(|i| format!("const C{i}: real = {i}\n")))
        .collect();
    let mut c = Client::start(dir.path());
    c.open(&u, &text);
    assert!(!c.diagnostics(&u).is_empty());
    let mut burst = Vec::new();
    for k in 0..30 {
        burst.extend(Client::frame(
            &json!({"jsonrpc": "2.0", "method": "textDocument/didChange",
            "params": {"textDocument": {"uri": u, "version": k + 2}, "contentChanges": [{
                "range": {"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 1}},
                "text": ""}]}}),
        ));
    }
    let start = std::time::Instant::now();
    c.send_raw(&burst);
    let r = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": u}}),
    );
    let elapsed = start.elapsed();
    assert!(r.get("result").is_some(), "{r}");
    let publishes = c.count_publishes(&u);
    eprintln!("30 queued keystrokes on 14,000 lines: {publishes} checks, {elapsed:?}");
    assert!(
        publishes <= 3,
        "{publishes} checks for one burst of 30 changes"
    );
    // The last check saw the last text.
    let d = c
        .notes
        .iter()
        .rev()
        .find(|n| n["params"]["uri"] == u.as_str())
        .expect("a publish");
    assert_eq!(d["params"]["diagnostics"], json!([]), "{d}");
    assert_eq!(c.finish(), 0);
}

/// Issue 23, item 8: a chain of open files, each importing the next, opened
/// at once: every one is checked about once, not once per file opened
/// after it (50 files: 1,275 checks before).
#[test]
fn rechecks_dependents_once_per_change() {
    let dir = tempfile::tempdir().expect("temp dir");
    let n = 50;
    let text = |i: usize| {
        if i + 1 < n {
            format!(
                "use f{}.X{}\nconst X{i}: real = X{} + 1\n",
                i + 1,
                i + 1,
                i + 1
            )
        } else {
            format!("const X{i}: real = 1\n")
        }
    };
    let paths: Vec<_> = (0..n)
        .map(|i| dir.path().join(format!("f{i}.fsa")))
        .collect();
    for (i, p) in paths.iter().enumerate() {
        std::fs::write(p, text(i)).expect("write");
    }
    let mut c = Client::start(dir.path());
    let mut burst = Vec::new();
    for (i, p) in paths.iter().enumerate() {
        burst.extend(Client::frame(&json!({"jsonrpc": "2.0", "method": "textDocument/didOpen",
            "params": {"textDocument": {"uri": uri(p), "languageId": "fsa", "version": 1, "text": text(i)}}})));
    }
    c.send_raw(&burst);
    let _ = c.request("textDocument/noSuchThing", json!({}));
    let total: usize = paths.iter().map(|p| c.count_publishes(&uri(p))).sum();
    eprintln!("{n} chained files opened at once: {total} checks");
    assert!(total <= 2 * n, "{total} checks for {n} files");
    // A change to the last file rechecks each of the others once.
    c.notes.clear();
    c.change_all(&uri(&paths[n - 1]), 2, "const Y: real = 1\n");
    let _ = c.request("textDocument/noSuchThing", json!({}));
    for p in &paths {
        assert_eq!(c.count_publishes(&uri(p)), 1, "{}", p.display());
    }
    let d = c
        .notes
        .iter()
        .find(|x| x["params"]["uri"] == uri(&paths[n - 2]))
        .expect("f48");
    assert_eq!(d["params"]["diagnostics"][0]["code"], "E0106", "{d}");
    assert_eq!(c.finish(), 0);
}

/// Issue 23, item 8: a document whose import failed is checked again when
/// that module opens as a buffer (not yet saved).
#[test]
fn rechecks_a_failed_import_when_it_opens() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (a, b) = (dir.path().join("a.fsa"), dir.path().join("b.fsa"));
    let (ua, ub) = (uri(&a), uri(&b));
    let a_text = "use b.X\nconst Y: real = X + 1\n";
    std::fs::write(&a, a_text).expect("write");
    let mut c = Client::start(dir.path());
    c.open(&ua, a_text);
    let d = c.diagnostics(&ua);
    assert!(
        d.iter().any(|x| x["message"]
            .as_str()
            .is_some_and(|m| m.contains("cannot read module"))),
        "{d:?}"
    );
    c.open(&ub, "const X: real = 2\n");
    assert!(c.diagnostics(&ub).is_empty());
    let _ = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(
        c.count_publishes(&ua),
        1,
        "a is checked again: {:?}",
        c.notes
    );
    assert!(c.diagnostics(&ua).is_empty());
    assert_eq!(c.finish(), 0);
}

/// Issue 23, item 8: modules resolve from the project root and `project`
/// lines are read as `fsac check` reads them, for a file in a subfolder.
#[test]
fn resolves_modules_as_fsac_check_does() {
    let dir = tempfile::tempdir().expect("temp dir");
    let root = dir.path();
    std::fs::write(root.join("fsa.toml"), "").expect("write");
    std::fs::create_dir_all(root.join("lib")).expect("mkdir");
    std::fs::create_dir_all(root.join("sub/deeper")).expect("mkdir");
    std::fs::write(root.join("lib/common.fsa"), "const K: real = 1\n").expect("write");
    let a = root.join("sub/a.fsa");
    let a_text = "use lib.common.K\nconst A: real = K\n";
    let b = root.join("sub/deeper/b.fsa");
    let b_text = "project \"../..\"\nuse lib.common.K\nconst B: real = K\n";
    std::fs::write(&a, a_text).expect("write");
    std::fs::write(&b, b_text).expect("write");
    for (p, t) in [(&a, a_text), (&b, b_text)] {
        let cli = Command::new(env!("CARGO_BIN_EXE_fsac"))
            .arg("check")
            .arg(p)
            .output()
            .expect("fsac check");
        assert!(
            cli.status.success(),
            "{}",
            String::from_utf8_lossy(&cli.stderr)
        );
        let mut c = Client::start(root);
        c.open(&uri(p), t);
        let d = c.diagnostics(&uri(p));
        assert!(d.is_empty(), "{}: {d:?}", p.display());
        assert_eq!(c.finish(), 0);
    }
}

/// Issue 23, item 20: an `evolve` item offers its item keys too, and
/// `state X =` does not offer the automaton being written.
#[test]
fn completion_in_evolve_and_states() {
    let dir = examples_copy();
    let spec = dir.path().join("explore.fsa");
    let explorer = dir.path().join("explorer.fsa");
    let spec_text = std::fs::read_to_string(&spec).expect("read");
    let text = std::fs::read_to_string(&explorer).expect("read");
    let (us, ue) = (uri(&spec), uri(&explorer));
    let mut c = Client::start(dir.path());
    c.open(&us, &spec_text);
    let _ = c.diagnostics(&us);
    let (l, col) = find(&spec_text, "    population: 200");
    let got = labels(&c.request("textDocument/completion", at(l, col + 6, &us)));
    for key in ["world", "skills", "reward", "population"] {
        assert!(got.iter().any(|g| g == key), "{key} in {got:?}");
    }
    // A file with two automata: the one being written is not offered, the other is.
    let two = format!(
        "{text}\nfsa Other -> success {{\n    start A\n    state A = ExitSuccess {{\n        failure -> A\n    }}\n    state B = \n}}\n"
    );
    // Opened whole first: completion on a half-typed line uses the last good table.
    c.open(&ue, &two.replace("    state B = \n", ""));
    let _ = c.diagnostics(&ue);
    c.change_all(&ue, 2, &two);
    let _ = c.diagnostics(&ue);
    let (l, col) = find(&two, "state B = ");
    let got = labels(&c.request("textDocument/completion", at(l, col + 10, &ue)));
    assert!(got.iter().any(|g| g == "RobotMove"), "{got:?}");
    assert!(!got.iter().any(|g| g == "Other"), "{got:?}");
    let edited = text.replacen(
        "    state NeuralNetwork_18 =",
        "    state New_1 = \n    state NeuralNetwork_18 =",
        1,
    );
    c.change_all(&ue, 3, &format!("{edited}\nfsa Other -> success {{\n    start A\n    state A = ExitSuccess {{\n        failure -> A\n    }}\n}}\n"));
    let _ = c.diagnostics(&ue);
    let (l, col) = find(&edited, "state New_1 = ");
    let got = labels(&c.request("textDocument/completion", at(l, col + 14, &ue)));
    assert!(got.iter().any(|g| g == "RobotMove"), "{got:?}");
    assert!(!got.iter().any(|g| g == "Explorer"), "{got:?}");
    assert_eq!(c.finish(), 0);
}

/// Incremental edits count lines and characters as the LSP spec does: a
/// lone CR ends a line, and a character past a line's end is the end of
/// its text, before a CR LF. The server counted only LF, so an edit on
/// the line after a lone CR landed at the end of the text, and one past
/// the end of a CR LF line split the CR from its LF.
#[test]
fn edits_count_lines_as_the_spec_does() {
    let dir = tempfile::tempdir().expect("temp dir");
    let u = uri(&dir.path().join("cr.fsa"));
    let mut c = Client::start(dir.path());
    let change = |c: &mut Client,
                  version: i64,
                  (l0, c0): (u32, u32),
                  (l1, c1): (u32, u32),
                  text: &str| {
        c.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": u, "version": version}, "contentChanges": [{
                "range": {"start": {"line": l0, "character": c0}, "end": {"line": l1, "character": c1}},
                "text": text}]}),
        );
    };
    // Lone CR: line 1 is `y`; deleting it leaves a clean file.
    c.open(&u, "const A: real = 1\ry");
    let d = c.diagnostics(&u);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(
        d[0]["range"]["start"],
        json!({"line": 1, "character": 0}),
        "{d:?}"
    );
    change(&mut c, 2, (1, 0), (1, 1), "");
    assert_eq!(c.diagnostics(&u), Vec::<Value>::new());
    // CR LF: character 18 of `const A: real = 1` (17 units) is its end, so
    // `2` makes `12`, not a lone CR and a line `2`.
    c.change_all(&u, 3, "const A: real = 1\r\nconst B: real = 2\r\n");
    assert_eq!(c.diagnostics(&u), Vec::<Value>::new());
    change(&mut c, 4, (0, 18), (0, 18), "2");
    assert_eq!(c.diagnostics(&u), Vec::<Value>::new());
    assert_eq!(c.finish(), 0);
}

/// Diagnostics' ranges come from the same index: an offset inside a line
/// break (a span ending after a CR, before its LF) is the end of its line,
/// not one unit past it; a lone CR starts a new line.
#[test]
fn positions_in_line_breaks_stay_in_their_line() {
    use fsac::lsp::lsp_types::Position;
    use fsac::lsp::text::LineIndex;
    let text = "ab\r\ncd\ref\n";
    let index = LineIndex::new(text);
    let at = |offset| index.position(text, offset);
    assert_eq!(at(2), Position::new(0, 2));
    assert_eq!(at(3), Position::new(0, 2), "between CR and LF");
    assert_eq!(at(4), Position::new(1, 0));
    assert_eq!(at(6), Position::new(1, 2));
    assert_eq!(at(7), Position::new(2, 0), "after a lone CR");
    assert_eq!(at(10), Position::new(3, 0));
    assert_eq!(index.offset(text, Position::new(0, 9)), 2);
    assert_eq!(index.offset(text, Position::new(2, 1)), 8);
    assert_eq!(index.offset(text, Position::new(3, 0)), 10);
}

/// Issue 23, item 8: on a big document (20,000 consts, under the limit)
/// requests reuse the check's syntax tree and one line index per version:
/// `documentSymbol` on 350,000 consts took 32 s (2.4 GB), a fresh parse and
/// its result built as a JSON tree three times over. `fsac/stats` counts the
/// work, so no timing is needed: one check and one parse for one version,
/// however many requests read it; and the outline is whole and right.
#[test]
fn big_documents_are_parsed_once_per_version() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("consts.fsa");
    let u = uri(&path);
    let n = 20_000;
    let text: String = (0..n)
        .map(|i| format!("const C{i}: real = {}\n", i % 10))
        .collect();
    let mut c = Client::start(dir.path());
    c.open(&u, &text);
    assert_eq!(c.diagnostics(&u), Vec::<Value>::new());
    let last = format!("C{}", n - 1);
    let last_line = format!("const {last}: real = {}", (n - 1) % 10);
    for _ in 0..3 {
        let r = c.request(
            "textDocument/documentSymbol",
            json!({"textDocument": {"uri": u}}),
        );
        let symbols = r["result"].as_array().expect("symbols");
        assert_eq!(symbols.len(), n, "one symbol per const");
        assert_eq!(symbols[0]["name"], "C0");
        let s = &symbols[n - 1];
        assert_eq!(s["name"], last.as_str());
        assert_eq!(s["detail"], "const");
        assert_eq!(s["kind"], 14, "SymbolKind::CONSTANT");
        let line = n as u32 - 1;
        assert_eq!(
            s["range"],
            json!({"start": {"line": line, "character": 0}, "end": {"line": line, "character": last_line.len()}})
        );
        assert_eq!(
            s["selectionRange"],
            json!({"start": {"line": line, "character": 6}, "end": {"line": line, "character": 6 + last.len()}})
        );
    }
    let line = n as u32 - 1;
    let h = c.request("textDocument/hover", at(line, 7, &u));
    assert!(h.get("error").is_none(), "{h}");
    let d = c.request("textDocument/definition", at(line, 7, &u));
    assert_eq!(
        d["result"]["range"]["start"],
        json!({"line": line, "character": 6}),
        "{d}"
    );
    let r = c.request("textDocument/completion", at(line, 7, &u));
    assert!(r.get("error").is_none(), "{r}");
    let stats = c.request("fsac/stats", json!({"textDocument": {"uri": u}}));
    assert_eq!(
        stats["result"],
        json!({"checks": 1, "parses": 1, "lineIndexes": 1}),
        "{stats}"
    );
    // A change makes a new version: checked and parsed once more.
    c.change_all(&u, 2, &text.replace("const C0:", "const D0:"));
    assert_eq!(c.diagnostics(&u), Vec::<Value>::new());
    let r = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": u}}),
    );
    assert_eq!(r["result"][0]["name"], "D0");
    let stats = c.request("fsac/stats", json!({"textDocument": {"uri": u}}));
    assert_eq!(
        stats["result"],
        json!({"checks": 2, "parses": 2, "lineIndexes": 2}),
        "{stats}"
    );
    assert_eq!(c.finish(), 0);
}

/// Hover on a property (where it is declared, and where a `satisfies`
/// claims it): the formula and its reading in words (issue 27).
#[test]
fn hover_reads_a_property_in_words() {
    let dir = examples_copy();
    let spec = dir.path().join("pregrasp.fsa");
    let text = std::fs::read_to_string(&spec).expect("read");
    let u = uri(&spec);
    let mut c = Client::start(dir.path());
    c.open(&u, &text);
    assert!(c.diagnostics(&u).is_empty());
    for needle in ["property found_first", "satisfies: found_first"] {
        let (l, col) = find(&text, needle);
        let col = col + needle.len() as u32 - 3;
        let h = c.request("textDocument/hover", at(l, col, &u));
        let v = h["result"]["contents"]["value"].as_str().unwrap_or("");
        assert!(
            v.contains("property found_first = Explorer.success before (Approach or RobotMoveTorso or ExitGraspable)"),
            "{needle}: {h}"
        );
        assert!(
            v.contains("not before `Explorer` returns `success`: (`Approach` runs, or (`RobotMoveTorso` runs, or `ExitGraspable` runs))"),
            "{needle}: {v}"
        );
    }
}
