//! The `imlove` binary: parses arguments and reports errors on one line.

use clap::Parser;

fn main() {
    // A closed stdout (e.g. `imlove eval --compare ... | head`) ends the process quietly, as it
    // does for other command-line tools, instead of a panic on the next print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = imlove::cli::Cli::parse();
    if let Err(e) = imlove::cli::run(cli) {
        // Context first, then causes; a cause already quoted by its parent is not repeated.
        let mut msg = String::new();
        for cause in e.chain().map(|c| c.to_string()) {
            if !msg.contains(&cause) {
                msg = if msg.is_empty() { cause } else { format!("{msg}: {cause}") };
            }
        }
        eprintln!("error: {}", imlove::error::one_line(msg));
        std::process::exit(1);
    }
}
