//! `fsac lsp`: the language server over stdio (JSON-RPC, `lsp-server`).
//!
//! The protocol's logic is `crate::lsp`; here are the transport, the
//! file-system loader it checks with, the read-only copy of the `std`
//! modules that definitions open, and the lifecycle: `initialize`, requests
//! and notifications until `shutdown`, then `exit` (status 0 after a
//! shutdown, 1 without, as the protocol says). A panic while answering is
//! caught and answered as an internal error: the server stays up.

use super::fs::FsLoader;
use super::Status;
use crate::lsp::{errors, Disk, Server};
use crate::source::Loader;
use lsp_server::{Connection, Message, Notification, Response};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/error_pages.rs"));

struct FsDisk;

impl Disk for FsDisk {
    fn loader(&self, entry: &str) -> Box<dyn Loader + '_> {
        Box::new(FsLoader::for_entry(Path::new(entry)))
    }
}

/// Writes the `std` modules (read-only) under the temporary folder, so a
/// definition in them opens as a file in any editor; `None` if it cannot.
fn std_dir() -> Option<String> {
    let dir: PathBuf = std::env::temp_dir().join(format!("fsac-std-{}", env!("CARGO_PKG_VERSION")));
    std::fs::create_dir_all(&dir).ok()?;
    for name in crate::stdlib::names() {
        let text = crate::stdlib::module(name)?;
        let path = dir.join(format!("{name}.fsa"));
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text) {
            super::fs::write_atomic(&path, text.as_bytes()).ok()?;
        }
        if let Ok(meta) = std::fs::metadata(&path) {
            let mut perms = meta.permissions();
            perms.set_readonly(true);
            let _ = std::fs::set_permissions(&path, perms);
        }
    }
    Some(dir.to_string_lossy().into_owned())
}

pub fn run() -> Status {
    let (connection, reader, writer) = stdio();
    let status = serve(&connection);
    // The writer thread ends once every sender is gone: drop the connection first.
    drop(connection);
    let _ = writer.join();
    // The reader may wait on stdin for ever; it ends with the process.
    drop(reader);
    status
}

/// lsp-server's stdio transport, except that a message whose body is not
/// JSON-RPC is skipped (with a line on stderr) instead of ending the server:
/// its frame was read whole, so the next message starts right after it.
fn stdio() -> (
    Connection,
    std::thread::JoinHandle<()>,
    std::thread::JoinHandle<()>,
) {
    use std::io::Write;
    let (to_server, from_client) = crossbeam_channel::bounded::<Message>(0);
    let (to_client, from_server) = crossbeam_channel::bounded::<Message>(0);
    let reader = std::thread::spawn(move || {
        let mut stdin = std::io::stdin().lock();
        loop {
            match Message::read(&mut stdin) {
                Ok(Some(msg)) => {
                    let exit = matches!(&msg, Message::Notification(n) if n.method == "exit");
                    if to_server.send(msg).is_err() || exit {
                        return;
                    }
                }
                Ok(None) => return,
                Err(e) if e.to_string().starts_with("malformed LSP payload") => {
                    eprintln!("fsac lsp: skipped a message that is not JSON-RPC: {e}");
                }
                Err(e) => {
                    eprintln!("fsac lsp: cannot read from the client: {e}");
                    return;
                }
            }
        }
    });
    let writer = std::thread::spawn(move || {
        let mut stdout = std::io::stdout().lock();
        for msg in from_server {
            if msg
                .write(&mut stdout)
                .and_then(|()| stdout.flush())
                .is_err()
            {
                return;
            }
        }
    });
    let connection = Connection {
        sender: to_client,
        receiver: from_client,
    };
    (connection, reader, writer)
}

fn serve(connection: &Connection) -> Status {
    let Ok((id, _params)) = connection.initialize_start() else {
        return Status::Failed;
    };
    let result = serde_json::json!({
        "capabilities": Server::capabilities(),
        "serverInfo": { "name": "fsac", "version": env!("CARGO_PKG_VERSION") },
    });
    if connection.initialize_finish(id, result).is_err() {
        return Status::Failed;
    }
    let mut server =
        Server::new(Box::new(FsDisk), std_dir(), ERROR_PAGES).with_help_base(super::help_base());
    let mut shut_down = false;
    for msg in &connection.receiver {
        match msg {
            Message::Request(req) => {
                let response = if shut_down {
                    Response::new_err(req.id, -32600, "the server is shutting down".into())
                } else if req.method == "shutdown" {
                    shut_down = true;
                    Response::new_ok(req.id, ())
                } else {
                    let (method, params) = (req.method.clone(), req.params);
                    match catch_unwind(AssertUnwindSafe(|| server.request(&method, params))) {
                        Ok(Ok(value)) => Response::new_ok(req.id, value),
                        Ok(Err((code, message))) => Response::new_err(req.id, code, message),
                        Err(_) => Response::new_err(
                            req.id,
                            errors::INTERNAL,
                            format!("fsac lsp failed on `{method}` (a bug: please report it)"),
                        ),
                    }
                };
                if connection.sender.send(response.into()).is_err() {
                    return Status::Failed;
                }
            }
            Message::Notification(n) if n.method == "exit" => {
                return if shut_down {
                    Status::Ok
                } else {
                    Status::Problems
                };
            }
            Message::Notification(n) => {
                if shut_down {
                    continue;
                }
                let (method, params) = (n.method, n.params);
                let out = catch_unwind(AssertUnwindSafe(|| server.notification(&method, params)))
                    .unwrap_or_default();
                for o in out {
                    let note = Notification::new(o.method.to_string(), o.params);
                    if connection.sender.send(note.into()).is_err() {
                        return Status::Failed;
                    }
                }
            }
            Message::Response(_) => {}
        }
    }
    // The client went away without `exit`.
    Status::Problems
}
