//! `fsac lsp`: the language server over stdio (JSON-RPC, `lsp-server`).
//!
//! The protocol's logic is `crate::lsp`; here are the transport (fsac's
//! bounded frame reader), the file-system loader it checks with (the
//! CLI's), the read-only copy of the `std` modules that definitions open
//! (in a private folder of the user's), and the lifecycle: `initialize`, requests
//! and notifications until `shutdown`, then `exit` (status 0 after a
//! shutdown, 1 without, as the protocol says). A panic while answering is
//! caught and answered as an internal error: the server stays up.

use super::fs::FsLoader;
use super::Status;
use crate::lsp::frame::{self, Frame};
use crate::lsp::{errors, Disk, Server};
use crate::source::Loader;
use lsp_server::{Message, Notification, RequestId, Response};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

// The editor refuses what `fsac check` refuses.
const _: () = assert!(frame::MAX_BUFFER_BYTES as u64 == super::fs::MAX_MODULE_BYTES);

include!(concat!(env!("OUT_DIR"), "/error_pages.rs"));

struct FsDisk;

impl Disk for FsDisk {
    fn loader(&self, entry: &str) -> Box<dyn Loader + '_> {
        Box::new(FsLoader::for_entry(Path::new(entry)))
    }
}

/// Writes the `std` modules (read-only) into a folder of this user's, so a
/// definition in them opens as a file in any editor; `Err(why)` if it
/// cannot. The folder's name is fixed (`fsac-std-VERSION-uUID` in the
/// temporary folder) so URIs stay the same across restarts, so another
/// user may have made it first: it is used only if it is a real folder (not
/// a link), owned by this user and closed to others (mode 0700, as it is
/// made). Files are created afresh (`create_new`, which follows no link)
/// and renamed into place; a link found there is replaced, never followed.
fn std_dir() -> Result<String, String> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt};
    let uid = own_uid().map_err(|e| format!("cannot tell this user's id: {e}"))?;
    let dir = std::env::temp_dir().join(format!("fsac-std-{}-u{uid}", env!("CARGO_PKG_VERSION")));
    let shown = dir.display();
    match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(format!("cannot make `{shown}`: {e}")),
    }
    let meta = std::fs::symlink_metadata(&dir).map_err(|e| format!("`{shown}`: {e}"))?;
    if !meta.file_type().is_dir() {
        return Err(format!("`{shown}` is not a folder (a link?)"));
    }
    if meta.uid() != uid {
        return Err(format!(
            "`{shown}` belongs to another user ({})",
            meta.uid()
        ));
    }
    if meta.mode() & 0o077 != 0 {
        return Err(format!(
            "`{shown}` is open to other users (mode {:o}; it must be 700)",
            meta.mode() & 0o777
        ));
    }
    for name in crate::stdlib::names() {
        let text = crate::stdlib::module(name).ok_or("a std module without text")?;
        let path = dir.join(format!("{name}.fsa"));
        let current = std::fs::symlink_metadata(&path)
            .ok()
            .filter(|m| m.file_type().is_file())
            .and_then(|_| std::fs::read(&path).ok());
        if current.as_deref() == Some(text.as_bytes()) {
            continue;
        }
        let tmp = dir.join(format!(".{name}.fsa.{}", std::process::id()));
        let _ = std::fs::remove_file(&tmp);
        let written = (|| {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o444)
                .open(&tmp)?;
            std::io::Write::write_all(&mut f, text.as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, &path)
        })();
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            return Err(format!("cannot write `{}`: {e}", path.display()));
        }
    }
    Ok(dir.to_string_lossy().into_owned())
}

/// This process's user id: the owner of `/proc/self` on Linux, else of a
/// file this process creates (std has no `getuid` without `unsafe`).
fn own_uid() -> std::io::Result<u32> {
    use std::os::unix::fs::MetadataExt;
    if let Ok(m) = std::fs::metadata("/proc/self") {
        return Ok(m.uid());
    }
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let probe = std::env::temp_dir().join(format!(".fsac-uid-{}-{nanos}", std::process::id()));
    let f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    let uid = f.metadata().map(|m| m.uid());
    let _ = std::fs::remove_file(&probe);
    uid
}

pub fn run() -> Status {
    let (receiver, sender, writer) = stdio();
    let status = serve(&receiver, &sender);
    // The writer thread ends once every sender is gone.
    drop(sender);
    let _ = writer.join();
    status
}

/// What the reader thread hands the server.
enum Incoming {
    Message(Message),
    /// A frame read past, or a body repaired: said on stderr (the editor's
    /// log of the server) and, when it was skipped, shown to the user.
    Skipped(String),
}

/// What the server hands the writer thread.
enum Outgoing {
    Message(Message),
    /// A request's result, already JSON text (`Server::request`): a big
    /// one is written as it is, never rebuilt as a `serde_json` tree.
    Result(RequestId, String),
}

impl From<Message> for Outgoing {
    fn from(m: Message) -> Outgoing {
        Outgoing::Message(m)
    }
}

impl From<Response> for Outgoing {
    fn from(r: Response) -> Outgoing {
        Outgoing::Message(r.into())
    }
}

impl From<Notification> for Outgoing {
    fn from(n: Notification) -> Outgoing {
        Outgoing::Message(n.into())
    }
}

impl Outgoing {
    /// One frame, as lsp-server writes its messages.
    fn write(&self, w: &mut impl std::io::Write) -> std::io::Result<()> {
        match self {
            Outgoing::Message(m) => m.write(w),
            Outgoing::Result(id, result) => {
                let id = serde_json::to_string(id)?;
                let head = format!("{{\"jsonrpc\":\"2.0\",\"id\":{id},\"result\":");
                let len = head.len() + result.len() + 1;
                write!(w, "Content-Length: {len}\r\n\r\n{head}")?;
                w.write_all(result.as_bytes())?;
                w.write_all(b"}")?;
                w.flush()
            }
        }
    }
}

/// The stdio transport: fsac's own frame reader (`crate::lsp::frame`,
/// bounded), and lsp-server's message writer. Messages the server has not
/// taken yet wait in a short queue, so a burst of changes is applied
/// before the next check.
fn stdio() -> (
    crossbeam_channel::Receiver<Incoming>,
    crossbeam_channel::Sender<Outgoing>,
    std::thread::JoinHandle<()>,
) {
    let (to_server, from_client) = crossbeam_channel::bounded::<Incoming>(QUEUE);
    let (to_client, from_server) = crossbeam_channel::bounded::<Outgoing>(0);
    // The reader may wait on stdin for ever; it ends with the process.
    std::thread::spawn(move || {
        let mut stdin = std::io::stdin().lock();
        loop {
            let incoming = match frame::read(&mut stdin) {
                Ok(Frame::Message { message, note }) => {
                    if let Some(n) = note {
                        eprintln!("fsac lsp: repaired a message: {n}");
                    }
                    Incoming::Message(message)
                }
                Ok(Frame::Skipped(why)) => {
                    eprintln!("fsac lsp: skipped a message: {why}");
                    Incoming::Skipped(why)
                }
                Ok(Frame::End) => return,
                Err(e) => {
                    eprintln!("fsac lsp: cannot read from the client: {e}");
                    return;
                }
            };
            let exit = matches!(&incoming, Incoming::Message(Message::Notification(n)) if n.method == "exit");
            if to_server.send(incoming).is_err() || exit {
                return;
            }
        }
    });
    let writer = std::thread::spawn(move || {
        let mut stdout = std::io::stdout().lock();
        for msg in from_server {
            if msg.write(&mut stdout).is_err() {
                return;
            }
        }
    });
    (from_client, to_client, writer)
}

/// Messages read ahead of the server: a burst of keystrokes fits, and the
/// memory held stays bounded (each message is at most `MAX_BODY_BYTES`).
const QUEUE: usize = 64;

/// How long a change waits for the next message before it is checked:
/// far below a keystroke's interval, far above the reader's time per frame.
const GRACE: std::time::Duration = std::time::Duration::from_millis(3);

/// The protocol's lifecycle: `initialize`, then messages until `exit`.
fn serve(
    receiver: &crossbeam_channel::Receiver<Incoming>,
    sender: &crossbeam_channel::Sender<Outgoing>,
) -> Status {
    let id = match wait_for_initialize(receiver, sender) {
        Ok(id) => id,
        Err(status) => return status,
    };
    let result = serde_json::json!({
        "capabilities": Server::capabilities(),
        "serverInfo": { "name": "fsac", "version": env!("CARGO_PKG_VERSION") },
    });
    if sender.send(Response::new_ok(id, result).into()).is_err() {
        return Status::Failed;
    }
    let std_dir = std_dir()
        .map_err(|why| {
            eprintln!("fsac lsp: definitions in `std` modules are off: {why}");
        })
        .ok();
    let mut session = Session {
        server: Server::new(Box::new(FsDisk), std_dir, ERROR_PAGES)
            .with_help_base(super::help_base()),
        sender,
        shut_down: false,
    };
    loop {
        let step = session
            .next_message(receiver)
            .and_then(|msg| session.handle(msg));
        if let Err(status) = step {
            return status;
        }
    }
}

/// Until `initialize`: a request is refused, a notification dropped (as
/// the protocol says). `Err` is the exit status if the client ends first.
fn wait_for_initialize(
    receiver: &crossbeam_channel::Receiver<Incoming>,
    sender: &crossbeam_channel::Sender<Outgoing>,
) -> Result<RequestId, Status> {
    loop {
        match receiver.recv() {
            Ok(Incoming::Message(Message::Request(req))) if req.method == "initialize" => {
                return Ok(req.id)
            }
            Ok(Incoming::Message(Message::Request(req))) => {
                let r = Response::new_err(req.id, -32002, "the server is not initialized".into());
                sender.send(r.into()).map_err(|_| Status::Failed)?;
            }
            Ok(Incoming::Message(Message::Notification(n))) if n.method == "exit" => {
                return Err(Status::Problems)
            }
            Ok(_) => {}
            Err(_) => return Err(Status::Failed),
        }
    }
}

/// The server after `initialize`. Each step's `Err` ends the session with
/// that exit status (`exit`, or a client gone).
struct Session<'a> {
    server: Server,
    sender: &'a crossbeam_channel::Sender<Outgoing>,
    shut_down: bool,
}

impl Session<'_> {
    fn send(&self, out: impl Into<Outgoing>) -> Result<(), Status> {
        self.sender.send(out.into()).map_err(|_| Status::Failed)
    }

    /// Checks what changed and sends the diagnostics.
    fn flush(&mut self) -> Result<(), Status> {
        let out = catch_unwind(AssertUnwindSafe(|| self.server.flush())).unwrap_or_default();
        for o in out {
            self.send(Notification::new(o.method.to_string(), o.params))?;
        }
        Ok(())
    }

    /// The next message from the client. What changed is checked only
    /// once no message waits: a burst of changes is checked once, at its
    /// last version.
    fn next_message(
        &mut self,
        receiver: &crossbeam_channel::Receiver<Incoming>,
    ) -> Result<Message, Status> {
        use crossbeam_channel::TryRecvError;
        loop {
            let incoming = match receiver.try_recv() {
                Ok(m) => m,
                Err(TryRecvError::Disconnected) => return Err(Status::Problems),
                // The reader may be mid-frame in a burst (or just unblocked by a
                // full queue): a moment's wait keeps the burst whole.
                Err(TryRecvError::Empty) if self.server.has_pending() => {
                    match receiver.recv_timeout(GRACE) {
                        Ok(m) => m,
                        Err(_) => {
                            self.flush()?;
                            continue;
                        }
                    }
                }
                // The client went away without `exit`.
                Err(TryRecvError::Empty) => receiver.recv().map_err(|_| Status::Problems)?,
            };
            match incoming {
                Incoming::Message(m) => return Ok(m),
                Incoming::Skipped(why) => self.send(Notification::new(
                    "window/showMessage".into(),
                    serde_json::json!({"type": 2, "message": format!("fsac lsp skipped a message: {why}")}),
                ))?,
            }
        }
    }

    fn handle(&mut self, msg: Message) -> Result<(), Status> {
        match msg {
            Message::Request(req) => {
                // A request answers on the latest text, its diagnostics sent first.
                if self.server.has_pending() && !self.shut_down {
                    self.flush()?;
                }
                let answer = self.answer(req);
                self.send(answer)
            }
            Message::Notification(n) if n.method == "exit" => Err(if self.shut_down {
                Status::Ok
            } else {
                Status::Problems
            }),
            Message::Notification(_) if self.shut_down => Ok(()),
            Message::Notification(n) => {
                let (method, params) = (n.method, n.params);
                let out = catch_unwind(AssertUnwindSafe(|| {
                    self.server.notification(&method, params)
                }))
                .unwrap_or_default();
                for o in out {
                    self.send(Notification::new(o.method.to_string(), o.params))?;
                }
                Ok(())
            }
            Message::Response(_) => Ok(()),
        }
    }

    /// The response to a request; a panic is answered as an internal error.
    fn answer(&mut self, req: lsp_server::Request) -> Outgoing {
        if self.shut_down {
            return Response::new_err(req.id, -32600, "the server is shutting down".into()).into();
        }
        if req.method == "shutdown" {
            self.shut_down = true;
            return Response::new_ok(req.id, ()).into();
        }
        let (method, params) = (req.method.clone(), req.params);
        match catch_unwind(AssertUnwindSafe(|| self.server.request(&method, params))) {
            Ok(Ok(json)) => Outgoing::Result(req.id, json),
            Ok(Err((code, message))) => Response::new_err(req.id, code, message).into(),
            Err(_) => Response::new_err(
                req.id,
                errors::INTERNAL,
                format!("fsac lsp failed on `{method}` (a bug: please report it)"),
            )
            .into(),
        }
    }
}
