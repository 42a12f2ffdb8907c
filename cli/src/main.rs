//! The `tapsim` command (see cli/README.md).

fn main() -> std::process::ExitCode {
    tapsim_cli::app::main(std::env::args_os())
}
