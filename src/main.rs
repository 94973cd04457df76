use clap::Parser;
use cyclify::cli::{Cli, run};

fn main() -> std::process::ExitCode {
    stop_cleanly_on_signals();
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match cli.command {
        Some(command) => run(command),
        None => start_editor(cli.file),
    }));
    match result {
        Ok(Ok(())) => std::process::ExitCode::SUCCESS,
        Ok(Err(e)) if closed_pipe(&e) => end_as_closed_pipe(),
        Ok(Err(e)) if e.downcast_ref::<cyclify::cli::ExitStatus>().is_some() => {
            let status = e.downcast_ref::<cyclify::cli::ExitStatus>().map_or(1, |s| s.code);
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "{}", cyclify::text::escaped_keeping_lines(&e.to_string()));
            std::process::ExitCode::from(status)
        }
        Ok(Err(e)) => {
            // Shown if it can be; the exit status says it either way.
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "error: {}", cyclify::text::escaped_keeping_lines(&format!("{e:#}")));
            std::process::ExitCode::FAILURE
        }
        Err(panic) if is_closed_pipe_message(panic.as_ref()) => end_as_closed_pipe(),
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// SIGINT (Ctrl-C), SIGTERM and SIGHUP remove the temporary files of unfinished writes, then
/// end the program as the signal would have.
#[cfg(unix)]
fn stop_cleanly_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else { return };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            cyclify::io::remove_temporary_files();
            let _ = signal_hook::low_level::emulate_default_handler(signal);
            std::process::exit(128 + signal);
        }
    });
}

#[cfg(not(unix))]
fn stop_cleanly_on_signals() {}

/// Printing to a closed pipe (`cyclify report ... | head`) panics inside `println!`: that panic
/// is kept quiet and ends the program as a closed pipe ends any filter (see `main`).
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_closed_pipe_message(info.payload()) {
            default(info);
        }
    }));
}

fn is_closed_pipe_message(payload: &(dyn std::any::Any + Send)) -> bool {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or_default();
    text.starts_with("failed printing to std") && text.contains("Broken pipe")
}

fn closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe))
}

/// Ends as `cat` does when its reader goes away: killed by SIGPIPE (status 141 in a shell),
/// after the temporary files of unfinished writes are removed.
fn end_as_closed_pipe() -> std::process::ExitCode {
    cyclify::io::remove_temporary_files();
    #[cfg(unix)]
    let _ = signal_hook::low_level::emulate_default_handler(signal_hook::consts::SIGPIPE);
    std::process::ExitCode::from(141)
}

#[cfg(feature = "gui")]
fn start_editor(file: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    cyclify::app::run(file)
}

#[cfg(not(feature = "gui"))]
fn start_editor(_file: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    anyhow::bail!("this build has no editor (built without the `gui` feature); use a subcommand, see --help")
}
