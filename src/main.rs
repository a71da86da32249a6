//! The `imlove` binary: parses arguments and reports errors on one line.

use clap::Parser;

mod cli;

fn main() {
    // A closed stdout (e.g. `imlove eval --compare ... | head`) ends the process quietly, as it
    // does for other command-line tools, instead of a panic on the next print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    keep_freed_memory();
    let cli = cli::Cli::parse();
    if let Err(e) = cli::run(cli) {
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

/// Memory freed by one graph call is kept for the next instead of going back to the system:
/// ONNX Runtime runs without its per-session arenas (`model::graphs`), so its tensors come from
/// malloc, and with these settings glibc neither maps blocks under 32 MB afresh nor trims the
/// heap. A pair then touches about a third fewer fresh pages (page faults 52k -> 33k, peak RSS
/// 224 -> 155 MB on a bench pair) and takes about 3% less time.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: mallopt only changes the allocator's thresholds; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}
