use std::process::ExitCode;

fn main() -> ExitCode {
    fogcal::cli::main()
}
