//! The `fsac` binary: everything lives in the library's `cli` module.

fn main() -> std::process::ExitCode {
    fsac::cli::main()
}
