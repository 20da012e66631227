//! `lsp_frames`: fsac's LSP frame reader (`fsac::lsp::frame`) on arbitrary
//! bytes. It never panics; it ends, giving at most one item per byte (each
//! item consumes input); every message it yields re-frames and reads back
//! as the same JSON; a body decoded alone (the same bytes as a frame's
//! body) gives a message or a reason, whatever its UTF-8 or its `\u`
//! escapes. Memory stays bounded by construction: no header line is kept
//! past `MAX_HEADER_LINE`, and no body buffer grows past the bytes that arrived.

use fsac::lsp::frame::{self, Frame};
use std::io::BufReader;

pub fn fuzz_lsp_frames(data: &[u8]) -> Result<(), String> {
    let mut r = BufReader::with_capacity(256, data);
    let mut items = 0usize;
    loop {
        let frame = frame::read(&mut r).map_err(|e| format!("an I/O error from a slice: {e}"))?;
        items += 1;
        if items > data.len() + 1 {
            return Err(format!(
                "{items} items from {} bytes: the reader does not advance",
                data.len()
            ));
        }
        match frame {
            Frame::End => break,
            Frame::Skipped(why) => {
                if why.is_empty() {
                    return Err("a frame skipped without a reason".into());
                }
            }
            Frame::Message { message, .. } => {
                let json =
                    serde_json::to_string(&message).map_err(|e| format!("serialize: {e}"))?;
                let mut bytes = Vec::new();
                message
                    .write(&mut bytes)
                    .map_err(|e| format!("write: {e}"))?;
                let mut again = BufReader::new(bytes.as_slice());
                match frame::read(&mut again) {
                    Ok(Frame::Message {
                        message: m,
                        note: None,
                    }) => {
                        let j = serde_json::to_string(&m).map_err(|e| format!("serialize: {e}"))?;
                        if j != json {
                            return Err(format!("re-framed message differs:\n{json}\n{j}"));
                        }
                    }
                    other => return Err(format!("a re-framed message reads as {other:?}: {json}")),
                }
            }
        }
    }
    // The bytes as one body: repaired or refused, never a panic.
    let _ = frame::decode(data);
    Ok(())
}

fn framed(body: &[u8]) -> Vec<u8> {
    let mut out = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    out.extend_from_slice(body);
    out
}

/// Seeds: a well-formed session, and each hostile frame of issue 23 (item 7).
pub fn seeds_lsp_frames() -> Vec<Vec<u8>> {
    let init = br#"{"jsonrpc":"2.0","id":1,"method":"initialize","params":{"capabilities":{}}}"#;
    let open = br#"{"jsonrpc":"2.0","method":"textDocument/didOpen","params":{"textDocument":{"uri":"file:///a.fsa","languageId":"fsa","version":1,"text":"const X: real = 1\n"}}}"#;
    let surrogate =
        br#"{"jsonrpc":"2.0","method":"x","params":{"t":"a\ud800b\udc00\ud83d\ude00\\ud800"}}"#;
    let mut session = framed(init);
    session.extend(framed(open));
    session.extend(framed(br#"{"jsonrpc":"2.0","id":2,"method":"shutdown"}"#));
    let mut not_utf8 = open.to_vec();
    not_utf8[60] = 0xff;
    vec![
        session,
        framed(surrogate),
        framed(&not_utf8),
        b"Content-Length: 100000000000\r\n\r\n{}".to_vec(),
        b"Content-Length: 18446744073709551615\r\n\r\n{}".to_vec(),
        b"Content-Length: 99999999999999999999999\r\n\r\n{}".to_vec(),
        [vec![b'X'; 3000], framed(init)].concat(),
        b"Content-Type: x\r\nno colon here\r\nContent-Length: 2\r\n\r\n{}".to_vec(),
        b"Content-Length: 40\r\n\r\n{\"jsonrpc\"".to_vec(),
    ]
}
