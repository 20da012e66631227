//! Standard output for every command. A reader that stops early (`fsac run
//! --trace | head -2`) closes the pipe; fsac then ends at once and quietly
//! with status 0, as a command whose reader had enough (`println!` would
//! panic with status 101). Any other write error is reported, status 2.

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
