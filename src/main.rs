//! The `imlove` binary: parses arguments and reports errors on one line.

use clap::Parser;

fn main() {
    let cli = imlove::cli::Cli::parse();
    if let Err(e) = imlove::cli::run(cli) {
        let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
        eprintln!("error: {}", imlove::error::one_line(msg.join(": ")));
        std::process::exit(1);
    }
}
