use clap::Parser;
use cyclify::cli::{Cli, run};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(command) => run(command),
        None => start_editor(cli.file),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(feature = "gui")]
fn start_editor(file: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    cyclify::app::run(file)
}

#[cfg(not(feature = "gui"))]
fn start_editor(_file: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    anyhow::bail!("this build has no editor (built without the `gui` feature); use a subcommand, see --help")
}
