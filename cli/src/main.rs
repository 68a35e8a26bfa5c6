//! The `biped` binary.

fn main() {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = biped_cli::run(std::env::args_os(), &mut stdout) {
        if let Some(clap_error) = e.downcast_ref::<clap::Error>() {
            clap_error.exit();
        }
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
