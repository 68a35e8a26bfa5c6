//! The `biped` binary.

fn main() {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = biped_cli::run(std::env::args_os(), &mut stdout) {
        if let Some(clap_error) = e.downcast_ref::<clap::Error>() {
            clap_error.exit();
        }
        // A reader that stops early (`biped ... | head`) is not an error of ours.
        if e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) {
            std::process::exit(0);
        }
        eprintln!("error: {}", biped_cli::error_message(&e));
        std::process::exit(biped_cli::exit::code(&e));
    }
}
