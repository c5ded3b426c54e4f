//! The `mograph` command line.

use clap::Parser;

fn main() -> std::process::ExitCode {
    // A bug must not show users a backtrace either: one line, exit code 101 as for any panic.
    std::panic::set_hook(Box::new(|info| {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic".into());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let what = what.replace('\n', " ");
        // `mograph inspect g.mgb | head`: the reader left, so `println!` cannot write. That
        // is the reader's choice, not a bug: stop quietly and successfully, as `cat` does.
        if what.starts_with("failed printing to stdout") && what.contains("Broken pipe") {
            std::process::exit(0);
        }
        eprintln!("error: internal error: {what}{at} (this is a bug in mograph; please report it)");
    }));
    let cli = mograph::cli::Cli::parse();
    match mograph::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One readable message (with its causes), never a backtrace.
            let mut msg = format!("error: {e}");
            for cause in e.chain().skip(1) {
                msg.push_str(&format!(": {cause}"));
            }
            eprintln!("{msg}");
            std::process::ExitCode::FAILURE
        }
    }
}
