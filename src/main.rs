//! The `ejecta` command line: parse, dispatch, report errors. Everything else lives in the library.

fn main() -> std::process::ExitCode {
    ejecta::cli::main()
}
