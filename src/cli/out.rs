//! Standard output and standard error for every command. A reader that
//! stops early (`fsac run --trace | head -2`) closes the pipe; fsac then ends
//! at once and quietly with status 0, as a command whose reader had enough
//! (`println!` would panic with status 101). Any other write error on
//! stdout is reported, status 2.
//!
//! Inside `cli/`, `eprintln!` is this module's (it shadows std's, so every
//! command's messages go through it without naming it): a message that
//! cannot be written (stderr closed by its reader, a full disk) is dropped,
//! and the command goes on to end with the status it would have had (std's
//! `eprintln!` panics, status 101).

use std::io::Write;

/// `println!` for the CLI: see the module header.
macro_rules! outln {
    () => { $crate::cli::out::bytes(b"\n") };
    ($($arg:tt)*) => { $crate::cli::out::line(format_args!($($arg)*)) };
}

/// `print!` for the CLI: see the module header.
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::out::bytes(format!($($arg)*).as_bytes()) };
}

/// `eprintln!` for the CLI: see the module header.
macro_rules! eprintln {
    () => { $crate::cli::out::err_line(format_args!("")) };
    ($($arg:tt)*) => { $crate::cli::out::err_line(format_args!($($arg)*)) };
}

/// Writes `args` and a newline to stderr; a failed write is ignored (see the module header).
pub fn err_line(args: std::fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = err
        .write_fmt(args)
        .and_then(|()| err.write_all(b"\n"))
        .and_then(|()| err.flush());
}

/// Writes `args` and a newline to stdout.
pub fn line(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    let res = out
        .write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if let Err(e) = res {
        gone(&e);
    }
}

/// Writes `bytes` to stdout.
pub fn bytes(bytes: &[u8]) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(bytes).and_then(|()| out.flush()) {
        gone(&e);
    }
}

fn gone(e: &std::io::Error) -> ! {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(0);
    }
    eprintln!("error: cannot write to stdout: {e}");
    std::process::exit(2);
}
